<!--
  pick_laptop.xml: PerAct2 bimanual_pick_laptop in MuJoCo, written from primitives with the numbers of
  PerAct2's model ([TTM]: RLBench's rlbench/task_ttms/bimanual_pick_laptop.ttm) and its task code
  (rlbench/bimanual_tasks/bimanual_pick_laptop.py), markusgrotz/RLBench@8af748c5.  Coordinates in comments are in the task-root frame (world (0.25, 0,
  0.752) at yaw 0); the task code places both free bodies with the root's sampled pose.
  Holder [TTM laptop_holder]: a box 0.4 x 0.3 x 0.1, 12 kg, dynamic, centred at (-0.014, -0.074), on the
  table.
  Laptop, CLOSED at start [TTM base, joint, lid]: the base 0.3473 x 0.253 x 0.0154, 1.351 kg, centred at
  (-0.029, -0.093), lying on the holder (its front edge, y -0.2195, flush with the holder's, -0.224); the lid
  0.34 x 0.245 x 0.001, 0.083 kg, lying on the base, on a hinge about x along the base's rear edge.  The
  hinge is at (-0.03, 0.033, 0.115) in the model, i.e. 0.126 behind the base's centre and 9 mm above it,
  and the lid's centre is 0.1246 in front of it: opened to vertical alone, the lid's centre stands at
  world 0.8577 + 0.009 + 0.1246 = 0.991, 9 mm short of the success height 1.0 (computed from the decoded model's frames directly: 0.992, 8 mm short);
  the laptop must be lifted.
  Joint [TTM joint]: PerAct2's values: position 104 deg = closed (jpos 1.8151 rad), range 0 .. 105 deg, opening
  lowers the angle (0 = opened 104 deg, 14 deg past vertical).  MuJoCo's `ref` keeps that numbering: the lid
  is written closed, at qpos = ref = 1.8151.  The closing stop is the base in CoppeliaSim (the lid cannot pass
  through it); MuJoCo filters parent-child contacts, so the joint's upper limit is the closed angle instead of
  the model's 105 deg.  The model's joint is free (a velocity motor with zero torque); here it has
  mujoco_notes.md §3.3's laptop-lid values: damping 0.05, frictionloss 0.3 N·m (the low end of the 0.3-0.5
  recommended; the lid's own gravity torque is at most 0.083 x 9.81 x 0.125 = 0.10 N·m, so the lid stays at
  whatever angle it is left), armature 0.001.
  Nothing is graspable in PerAct2's task: the laptop is held by friction in both grasp modes.
  qpos: holder_joint 18-24, laptop_joint 25-31, lid_joint 32.
  Success (task code): the lid's centre at world z >= 1.0 (RLBench's LiftedCondition(lid, 1.0)).
-->
<mujoco model="pick_laptop">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="holder" rgba="0.35 0.36 0.40 1"/>
    <material name="laptop" rgba="0.72 0.73 0.76 1"/>
    <material name="lid" rgba="0.60 0.61 0.65 1"/>
  </asset>

  <worldbody>
    <!-- Holder: its centre 0.05 above the table top. -->
    <body name="laptop_holder" pos="0.236 -0.074 0.800">
      <freejoint name="holder_joint"/>
      <geom name="laptop_holder" type="box" size="0.2 0.15 0.05" mass="12" material="holder" friction="1 0.005 0.0001"/>
    </body>
    <!-- Laptop base on the holder's top (0.850): centre 0.0077 above it.  Friction 1.0 on the holder (the
         push slides it) and condim 4 so a pinch of its edge does not let it spin about the squeeze. -->
    <body name="laptop" pos="0.221 -0.093 0.8577">
      <freejoint name="laptop_joint"/>
      <geom name="base" type="box" size="0.17365 0.1265 0.0077" mass="1.351" material="laptop" friction="1 0.02 0.0001" condim="4"/>
      <!-- The lid's frame at its centre (RLBench's LiftedCondition reads the lid shape's position), closed on the
           base's top (centre 0.0082 above the base's); the hinge on the base's rear edge, 0.1246 behind the
           lid's centre and 0.0008 above it.  Axis +x: lowering the angle from `ref` turns the lid's front edge up. -->
      <body name="lid" pos="0.001 0.0016 0.0082">
        <joint name="lid_joint" type="hinge" axis="1 0 0" pos="-0.002 0.1244 0.0008" ref="1.8151" range="0 1.8151" limited="true"
               damping="0.05" frictionloss="0.3" armature="0.001"/>
        <geom name="lid" type="box" size="0.17 0.1225 0.0005" mass="0.083" material="lid" friction="1 0.02 0.0001" condim="4"/>
      </body>
    </body>
  </worldbody>
</mujoco>
