<!--
  put_bottle_in_fridge.xml: PerAct2 bimanual_put_bottle_in_fridge (BF) in MuJoCo, written from primitives.
  Numbers from PerAct2's model ([TTM]: RLBench's rlbench/task_ttms/bimanual_put_bottle_in_fridge.ttm) and its
  task code (rlbench/bimanual_tasks/bimanual_put_bottle_in_fridge.py), markusgrotz/RLBench@8af748c5; positions in the task-root frame at yaw 0, root at world (0.25, 0, 0.752).

  Fridge [TTM fridge_base]: static (RLBench's is_static_workspace: the fridge never moves), base centre at
  root (0.4166, 0.2916), yaw 45 deg, 0.344 wide x 0.2445 deep x 0.955 tall (z -0.0016 .. 0.9536).  The body
  frame `fridge` below is that base: local x = depth (+x into the fridge, its front face at x = -0.1223,
  facing world (-1, -1)/sqrt2), local y = width (the hinges at -y, the handles at +y), z up from the root.
  Shelves [TTM shelf0..2]: 0.3423 wide, at z 0.0346 (0.2295 deep), 0.3746 (0.2295) and 0.6768 (0.1913),
  their centres 0.007 / 0.007 / 0.025 behind the base centre.  The walls' 1 cm thickness is this port's
  choice (the model's cabinet is a mesh); the shelves keep the model's width and overlap the side walls,
  which is harmless between static geoms.
  Doors [TTM door_bottom, door_top, bottom_joint, top_joint]: vertical hinges at root (0.4499, 0.0833), i.e.
  local (-0.1237, -0.1708), range 0 .. 90 deg, closed (0) at start; the plates 0.0287 thick x 0.344 wide,
  bottom z 0.033 .. 0.392, top 0.403 .. 0.948, centred 0.0292 in front of and 0.1695 along the hinge line.
  Opening turns the handle edge out of the fridge (+ about z).  Masses 0.056 and 0.085 kg [TTM].
  Brakes [TTM: velocity motor at 0 with max torque 2.64 N.m (bottom), 0.052 N.m (top)] are the joints'
  frictionloss (a Coulomb torque up to that value: the same brake).  damping 1 N.m.s/rad and armature 0.01
  are mujoco_notes.md section 3's recommendation for fridge doors (damping 1-2; armature 0.01-0.05): they
  keep a bumped door from swinging on.  (Section 3's frictionloss 0.5 is overridden by the model's brake.)
  Handles: vertical bars of diameter 0.0115 [TTM], the top one 0.5355 long [TTM], the bottom one 0.34
  (this port's: the door's height less 2 cm); each on two standoffs.  Where a bar stands is not in the
  model (it is part of the visual mesh): here 0.317 along the door from the hinge line, where PerAct2's
  demonstration grasps the top handle [TTM waypoint1], and 0.035 in front of the door's face (CHOICE: room
  for the fingers between bar and door).
  Success sensor [TTM success]: a box 0.3188 (width) x 0.1913 (depth) from z 0.3798 up 0.1275, centred on
  the base (0.0004 deep, -0.007 wide): the lower part of the top-door compartment, just above shelf1.
  Group 5: never rendered, never collides.
  Bottle [TTM bottle]: 0.155 tall, 0.112 kg [TTM mass field 0.1119 = 0.0098 neck + 0.1021 body]: a body of
  diameter 0.0357 (0 .. 0.102 above its base) and a neck of 0.0127 (0.1020 .. 0.155); its origin at the
  middle of its height as the model's.  Graspable in RLBench (SPEC.graspables).  The task code samples it
  in `fridge_root` (plane 0.45 x 0.225, yaw 45 deg, set to world (0.05, -0.275, 0.752) [task code]).
-->
<mujoco model="put_bottle_in_fridge">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="fridge" rgba="0.88 0.89 0.90 1"/>
    <material name="fridge_door" rgba="0.80 0.82 0.84 1"/>
    <material name="fridge_shelf" rgba="0.70 0.78 0.82 1"/>
    <material name="handle" rgba="0.25 0.25 0.28 1"/>
    <material name="bottle" rgba="0.15 0.55 0.25 1"/>
  </asset>

  <default>
    <default class="fridge_door">
      <!-- damping/armature: mujoco_notes.md section 3; frictionloss: the model's brake (set per joint). -->
      <joint type="hinge" axis="0 0 1" range="0 1.5708" limited="true" damping="1" armature="0.01"/>
      <geom material="fridge_door" friction="1 0.005 0.0001"/>
    </default>
  </default>

  <worldbody>
    <!-- The fridge base: root (0.4166, 0.2916) + task root (0.25, 0, 0.752), yaw 45 deg. -->
    <body name="fridge" pos="0.6666 0.2916 0.752" quat="0.9238795 0 0 0.3826834">
      <geom name="fridge_back" type="box" size="0.005 0.172 0.4776" pos="0.1173 0 0.476" material="fridge"/>
      <geom name="fridge_side_hinge" type="box" size="0.1223 0.005 0.4776" pos="0 -0.167 0.476" material="fridge"/>
      <geom name="fridge_side_handle" type="box" size="0.1223 0.005 0.4776" pos="0 0.167 0.476" material="fridge"/>
      <geom name="fridge_bottom" type="box" size="0.1223 0.172 0.0158" pos="0 0 0.0142" material="fridge"/>
      <geom name="fridge_top" type="box" size="0.1223 0.172 0.005" pos="0 0 0.9486" material="fridge"/>
      <geom name="shelf2" type="box" size="0.11475 0.17115 0.0048" pos="0.007 0 0.0346" material="fridge_shelf"/>
      <geom name="shelf1" type="box" size="0.11475 0.17115 0.0048" pos="0.007 0 0.3746" material="fridge_shelf"/>
      <geom name="shelf0" type="box" size="0.09565 0.17115 0.0048" pos="0.0247 0 0.6768" material="fridge_shelf"/>
      <geom name="success" type="box" size="0.09565 0.1594 0.06375" pos="0.0004 -0.007 0.44355"
            contype="0" conaffinity="0" group="5" density="0" rgba="0 0 0 0"/>
      <site name="fridge_hinge" class="marker" pos="-0.1237 -0.1708 0.476" size="0.005"/>

      <body name="door_bottom" pos="-0.1237 -0.1708 0">
        <joint name="bottom_joint" class="fridge_door" frictionloss="2.64"/>
        <geom name="door_bottom" class="fridge_door" type="box" size="0.01435 0.17215 0.1798" pos="-0.0292 0.1695 0.2126" mass="0.056"/>
        <geom name="handle_bottom" class="fridge_door" type="capsule" size="0.00575" fromto="-0.0786 0.3171 0.06 -0.0786 0.3171 0.36" mass="0.01" material="handle"/>
        <geom class="fridge_door" type="box" size="0.0175 0.005 0.005" pos="-0.061 0.3171 0.065" mass="0.002" material="handle"/>
        <geom class="fridge_door" type="box" size="0.0175 0.005 0.005" pos="-0.061 0.3171 0.355" mass="0.002" material="handle"/>
      </body>

      <body name="door_top" pos="-0.1237 -0.1708 0">
        <joint name="top_joint" class="fridge_door" frictionloss="0.052"/>
        <geom name="door_top" class="fridge_door" type="box" size="0.01435 0.1721 0.27255" pos="-0.0292 0.1695 0.6753" mass="0.085"/>
        <geom name="handle_top" class="fridge_door" type="capsule" size="0.00575" fromto="-0.0786 0.3171 0.4076 -0.0786 0.3171 0.9431" mass="0.01" material="handle"/>
        <geom class="fridge_door" type="box" size="0.0175 0.005 0.005" pos="-0.061 0.3171 0.42" mass="0.002" material="handle"/>
        <geom class="fridge_door" type="box" size="0.0175 0.005 0.005" pos="-0.061 0.3171 0.93" mass="0.002" material="handle"/>
        <!-- PerAct2's demonstration takes the handle at root z 0.545 [TTM waypoint1]. -->
        <site name="handle_top_grasp" class="marker" pos="-0.0786 0.3171 0.545" size="0.004"/>
      </body>
    </body>

    <!-- The bottle at the model's place (fridge_root child [TTM]: root (-0.2012, -0.3178)), upright on the
         table; the task code resamples it.  condim 4 and friction 1 as the other task objects; stiff
         contacts (solref 0.004, solimp 0.99-0.999, solmix 100 so they win over the pads' softer setting) as
         the handover items': with the pads' default the bottle tilts in the grip on the carry's fast moves. -->
    <body name="bottle" pos="0.0488 -0.3178 0.8275">
      <freejoint name="bottle_joint"/>
      <!-- The body's side is a capsule (its lower cap inside the base disc) so that the pads meet it through
           MuJoCo's analytic capsule-box contact; a cylinder's side meets a pad through the general convex
           collider, one contact point that jumps along the line of contact, and the grasp's contacts flicker.
           The base disc (the bottom 0.018 of the body) stands it on the table and the shelf. -->
      <geom name="bottle_body" type="capsule" size="0.01785" fromto="0 0 -0.0595 0 0 0.00635" mass="0.0850"
            friction="1.0 0.02 0.0001" condim="4" solref="0.004 1" solimp="0.99 0.999 0.001" solmix="100" material="bottle"/>
      <geom name="bottle_base" type="cylinder" size="0.01785 0.009" pos="0 0 -0.0685" mass="0.0171"
            friction="1.0 0.02 0.0001" condim="4" solref="0.004 1" solimp="0.99 0.999 0.001" solmix="100" material="bottle"/>
      <geom name="bottle_neck" type="cylinder" size="0.00635 0.0265" pos="0 0 0.051" mass="0.0098"
            friction="1.0 0.02 0.0001" condim="4" solref="0.004 1" solimp="0.99 0.999 0.001" solmix="100" material="bottle"/>
    </body>
  </worldbody>
</mujoco>
