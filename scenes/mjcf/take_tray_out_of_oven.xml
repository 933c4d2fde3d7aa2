<!--
  take_tray_out_of_oven.xml: PerAct2 bimanual_take_tray_out_of_oven (TO) in MuJoCo, written from primitives.
  Numbers from PerAct2's model ([TTM]: RLBench's rlbench/task_ttms/bimanual_take_tray_out_of_oven.ttm) and its
  task code (rlbench/bimanual_tasks/bimanual_take_tray_out_of_oven.py), markusgrotz/RLBench@8af748c5.  Everything hangs off the free body `oven`, whose frame is RLBench's boundary root
  `oven_boundary_root` [TTM: root (0.025, 0.064), yaw 52.6 deg; a plane 0.3 x 0.55 in front of the oven]:
  the task code places that root in the workspace (yaw 52.6 deg +-45 deg) as RLBench's _place_task does.
  In this frame (read from the model by turning its root-frame positions by -52.6 deg): x points into the
  oven (the rack slides out along -x [TTM oven_tray_joint's axis]; the demonstration pulls the tray out along
  -x), y along its width, z up from the task root (0.752).

  Oven body [TTM oven AABB x -0.105..0.62, y 0.008..0.707, z 0..0.673 in the root frame, i.e. 0.44 deep x 0.58
  wide about (0.3745, -0.0066) here; stove top at z 0.58 [TTM oven_stove_top0 0.5789]]: the mesh is not
  copied; boxes make its cabinet: the front face at x 0.172, a cavity 0.49 wide (y -0.255..0.235, 1 cm each
  side of the rack) from z 0.10 to 0.45 and back to x 0.5645, a 0.13 thick top block up to the stove top at
  0.58, and a knob panel at the back up to 0.673.  Mass 57.27 kg [TTM oven_base mass]: heavy enough that the
  arms pulling the door and the rack do not shift it (its free joint exists only so the task can place it).
  Door [TTM oven_door, oven_door_joint]: a plate 0.55 wide x 0.012, bottom-hinged about y at z 0.1005, 0.1636
  (the model's plate centre, 2.6 cm in front of its joint's position; the hinge here runs along the plate's
  bottom edge so that it turns in place).  The model's plate is 0.348 tall from 6 mm below its hinge; here
  it rises 0.342 from the hinge (top at 0.4424 as the model's).  0.1 kg [TTM mass field].  Joint: RLBench's
  0..90 deg with 90 = closed (vertical) at start and 0 = open (horizontal) [TTM jpos 1.5708]: `ref` 1.5708
  makes the plate as written the closed door, and qpos the model's angle.  Brake [TTM: velocity motor 0,
  max 1.0 N.m] = frictionloss 1.0, which also holds the 0.1 kg door (at most 0.17 N.m of gravity) wherever it
  is let go; damping 1 N.m.s/rad and armature 0.01 from mujoco_notes.md section 3 (oven door: damping 1-2).
  Handle: a bar 0.54 long [TTM] of diameter 0.016 (the notes' drawer bar: not in the model), 0.035 in front
  of the door's face (CHOICE, room for the fingers) at z 0.394, where PerAct2's demonstration grasps it
  [TTM waypoint1: root z 0.3935], on two standoffs.
  Rack [TTM oven_tray, oven_tray_joint]: 0.29 deep x 0.47 wide x 0.01 at (0.403, -0.010, 0.288), 1.363 kg,
  a slide along -x, 0 .. 0.30 m, in at start.  Brake [TTM 0.1 N] = frictionloss 0.1; damping 5 N.s/m and
  armature 0.03 from mujoco_notes.md section 3 (drawers: damping 5-10, armature 0.01-0.05).  The slide joint
  carries it (no rails: its contacts with the oven are parent-child and MuJoCo filters them).
  Success sensor [TTM success, a child of oven_tray]: a box 0.30 x 0.50 from the rack's mid-plane up 0.02
  (z 0.288 .. 0.308), moving with the rack.  Group 5: never rendered, never collides.
  Tray [TTM tray]: 0.21 deep x 0.30 wide x 0.005, 0.315 kg, on the rack at (0.3173, -0.0625, 0.2955): its front
  edge overhangs the rack's by 4.6 cm, where the demonstration grasps it [TTM waypoint5].  A free body,
  graspable in RLBench (SPEC.graspables).
-->
<mujoco model="take_tray_out_of_oven">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="oven" rgba="0.78 0.78 0.80 1"/>
    <material name="oven_dark" rgba="0.20 0.20 0.22 1"/>
    <material name="oven_door" rgba="0.30 0.30 0.34 1"/>
    <material name="rack" rgba="0.60 0.60 0.62 1"/>
    <material name="tray" rgba="0.45 0.30 0.20 1"/>
    <material name="handle" rgba="0.85 0.85 0.87 1"/>
  </asset>

  <worldbody>
    <!-- The boundary root at its model pose: root (0.025, 0.064) + task root (0.25, 0, 0.752), yaw 52.6. -->
    <body name="oven" pos="0.275 0.064 0.752" quat="0.89649 0 0 0.44307">
      <freejoint name="oven_joint"/>
      <geom name="oven_bottom" type="box" size="0.21125 0.29 0.051" pos="0.38325 -0.0066 0.049" mass="20" material="oven"/>
      <geom name="oven_side_a" type="box" size="0.21125 0.02075 0.175" pos="0.38325 -0.27585 0.275" mass="5" material="oven"/>
      <geom name="oven_side_b" type="box" size="0.21125 0.02405 0.175" pos="0.38325 0.25935 0.275" mass="5" material="oven"/>
      <geom name="oven_back" type="box" size="0.015 0.245 0.175" pos="0.5795 -0.010 0.275" mass="4" material="oven"/>
      <geom name="oven_top" type="box" size="0.21125 0.29 0.065" pos="0.38325 -0.0066 0.515" mass="18" material="oven"/>
      <geom name="oven_panel" type="box" size="0.015 0.29 0.0465" pos="0.5795 -0.0066 0.6265" mass="5.27" material="oven_dark"/>
      <site name="oven_front" class="marker" pos="0.172 -0.0066 0.275" size="0.005"/>

      <!-- Door: its frame on the hinge line, the plate written closed (vertical) at qpos = ref = 90 deg. -->
      <body name="oven_door" pos="0.1636 -0.0066 0.1005">
        <joint name="oven_door_joint" type="hinge" axis="0 1 0" ref="1.5708" range="0 1.5708" limited="true"
               frictionloss="1.0" damping="1" armature="0.01"/>
        <geom name="oven_door" type="box" size="0.006 0.275 0.171" pos="0 0 0.171" mass="0.08" material="oven_door"/>
        <geom name="oven_handle" type="capsule" size="0.008" fromto="-0.041 -0.27 0.2935 -0.041 0.27 0.2935" mass="0.015" material="handle"/>
        <geom type="box" size="0.0175 0.006 0.006" pos="-0.0235 -0.25 0.2935" mass="0.0025" material="handle"/>
        <geom type="box" size="0.0175 0.006 0.006" pos="-0.0235 0.25 0.2935" mass="0.0025" material="handle"/>
        <!-- PerAct2's demonstration grasps the handle 0.147 toward -y of the rack's centre [TTM waypoint1]. -->
        <site name="oven_handle_grasp" class="marker" pos="-0.041 -0.1504 0.2935" size="0.004"/>
      </body>

      <body name="oven_tray" pos="0.403 -0.010 0.288">
        <joint name="oven_tray_joint" type="slide" axis="-1 0 0" range="0 0.30" limited="true"
               frictionloss="0.1" damping="5" armature="0.03"/>
        <geom name="oven_tray" type="box" size="0.145 0.235 0.005" mass="1.363" material="rack"/>
        <geom name="success" type="box" size="0.15 0.25 0.01" pos="0 0 0.01" contype="0" conaffinity="0"
              group="5" density="0" rgba="0 0 0 0"/>
      </body>
    </body>

    <body name="tray" pos="0.5175 0.2783 1.0475">
      <freejoint name="tray_joint"/>
      <geom name="tray" type="box" size="0.105 0.15 0.0025" mass="0.315" friction="1.0 0.02 0.0001" condim="4" material="tray"/>
    </body>
  </worldbody>
</mujoco>
