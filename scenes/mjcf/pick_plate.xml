<!--
  pick_plate.xml: PerAct2 bimanual_pick_plate in MuJoCo.
  A plate of Ø0.15 m, 0.018 m tall, at task-root offset (-0.03, -0.31), origin 0.008 above its bottom.
  It is a dish: a foot (an octagon of four boxes, Ø0.092) and a rim of 24 boxes, 3 mm thick, rising
  at 24.3 degrees from r = 0.044 to the edge at r = 0.075. Pressing the rim down on one side pivots the
  plate about the foot's edge and lifts the opposite rim about 6 cm, so a gripper can take it.
  Success (task code): plate origin z >= 1.0 (world).
  The task code places the plate through its free joint at reset: plate_joint qpos[18:25], qvel[18:24].
  This file's rim and foot geoms were generated from those dimensions (24 segments).
-->
<mujoco model="pick_plate">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="plate" rgba="0.92 0.92 0.88 1"/>
  </asset>

  <default>
    <default class="plate">
      <!-- Ceramic on the table and on the pads: friction 1 (the pads' 1.8 wins in a grasp); condim 4
           adds torsional friction, so the plate does not spin about the grip. -->
      <geom material="plate" friction="1 0.02 0.0001" condim="4"/>
    </default>
  </default>

  <worldbody>
    <body name="plate" pos="0.22 -0.31 0.760">
      <freejoint name="plate_joint"/>
      <!-- 0.2 kg, the mass of a small ceramic side plate (PerAct2's model says 0.000527 kg, 0.5 g, which no
           plate weighs); inertia of a thin disc of radius 0.075. -->
      <inertial pos="0 0 0" mass="0.2" diaginertia="0.00028 0.00028 0.00056"/>
      <geom name="plate_foot0" class="plate" type="box" size="0.046 0.019 0.002" pos="0 0 -0.0060" quat="1.000000 0 0 0.000000"/>
      <geom name="plate_foot1" class="plate" type="box" size="0.046 0.019 0.002" pos="0 0 -0.0060" quat="0.923880 0 0 0.382683"/>
      <geom name="plate_foot2" class="plate" type="box" size="0.046 0.019 0.002" pos="0 0 -0.0060" quat="0.707107 0 0 0.707107"/>
      <geom name="plate_foot3" class="plate" type="box" size="0.046 0.019 0.002" pos="0 0 -0.0060" quat="0.382683 0 0 0.923880"/>
      <geom name="plate_rim0" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.05950 0.00000 0.0015" quat="0.977592 0.000000 -0.210511 0.000000"/>
      <geom name="plate_rim1" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.05747 0.01540 0.0015" quat="0.969228 0.027477 -0.208710 0.127601"/>
      <geom name="plate_rim2" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.05153 0.02975 0.0015" quat="0.944281 0.054484 -0.203338 0.253019"/>
      <geom name="plate_rim3" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.04207 0.04207 0.0015" quat="0.903177 0.080559 -0.194486 0.374108"/>
      <geom name="plate_rim4" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.02975 0.05153 0.0015" quat="0.846619 0.105255 -0.182308 0.488796"/>
      <geom name="plate_rim5" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.01540 0.05747 0.0015" quat="0.775576 0.128151 -0.167009 0.595120"/>
      <geom name="plate_rim6" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.00000 0.05950 0.0015" quat="0.691262 0.148853 -0.148853 0.691262"/>
      <geom name="plate_rim7" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.01540 0.05747 0.0015" quat="0.595120 0.167009 -0.128151 0.775576"/>
      <geom name="plate_rim8" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.02975 0.05153 0.0015" quat="0.488796 0.182308 -0.105255 0.846619"/>
      <geom name="plate_rim9" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.04207 0.04207 0.0015" quat="0.374108 0.194486 -0.080559 0.903177"/>
      <geom name="plate_rim10" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.05153 0.02975 0.0015" quat="0.253019 0.203338 -0.054484 0.944281"/>
      <geom name="plate_rim11" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.05747 0.01540 0.0015" quat="0.127601 0.208710 -0.027477 0.969228"/>
      <geom name="plate_rim12" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.05950 0.00000 0.0015" quat="0.000000 0.210511 -0.000000 0.977592"/>
      <geom name="plate_rim13" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.05747 -0.01540 0.0015" quat="-0.127601 0.208710 0.027477 0.969228"/>
      <geom name="plate_rim14" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.05153 -0.02975 0.0015" quat="-0.253019 0.203338 0.054484 0.944281"/>
      <geom name="plate_rim15" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.04207 -0.04207 0.0015" quat="-0.374108 0.194486 0.080559 0.903177"/>
      <geom name="plate_rim16" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.02975 -0.05153 0.0015" quat="-0.488796 0.182308 0.105255 0.846619"/>
      <geom name="plate_rim17" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.01540 -0.05747 0.0015" quat="-0.595120 0.167009 0.128151 0.775576"/>
      <geom name="plate_rim18" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="-0.00000 -0.05950 0.0015" quat="-0.691262 0.148853 0.148853 0.691262"/>
      <geom name="plate_rim19" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.01540 -0.05747 0.0015" quat="-0.775576 0.128151 0.167009 0.595120"/>
      <geom name="plate_rim20" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.02975 -0.05153 0.0015" quat="-0.846619 0.105255 0.182308 0.488796"/>
      <geom name="plate_rim21" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.04207 -0.04207 0.0015" quat="-0.903177 0.080559 0.194486 0.374108"/>
      <geom name="plate_rim22" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.05153 -0.02975 0.0015" quat="-0.944281 0.054484 0.203338 0.253019"/>
      <geom name="plate_rim23" class="plate" type="box" size="0.0170 0.0100 0.0015" pos="0.05747 -0.01540 0.0015" quat="-0.969228 0.027477 0.208710 0.127601"/>
    </body>
  </worldbody>
</mujoco>
