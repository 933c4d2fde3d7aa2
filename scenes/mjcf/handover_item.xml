<!--
  handover_item.xml: PerAct2 bimanual_handover_item in MuJoCo.
  Five cubes of 0.04 m (0.064 kg, RLBench ttm), item0 .. item4, on the table inside RLBench's
  handover_item_boundary (0.464 x 0.305 centred at task-root offset (0, 0.225), i.e. world
  (0.25, 0.225), in the left arm's half).  The task is a static workspace: only the cubes are
  placed (position and yaw) at reset, through their free joints; the positions below are
  placeholders.  item0 takes the variation colour (red, green, blue, yellow, purple), the others
  the remaining colours; colours are set by the task code.
  Success (task code): item0 held by the right gripper, not by the left, and its centre at
  world z >= 0.8.
  qpos: item<i>_joint at 18 + 7 i (x y z qw qx qy qz).
-->
<mujoco model="handover_item">
  <include file="bimanual_panda.xml"/>

  <default>
    <!-- friction 1.0 (the pads' 1.8 wins when combined; MuJoCo takes the max); condim 4 adds torsional
         friction so a cube squeezed by one pair of pads does not spin about the squeeze axis. -->
    <default class="item">
      <geom type="box" size="0.02 0.02 0.02" mass="0.064" friction="1.0 0.02 0.0001" condim="4" solref="0.004 1" solimp="0.99 0.999 0.001" solmix="100" rgba="0.5 0.5 0.5 1"/>
    </default>
  </default>

  <worldbody>
    <body name="item0" pos="0.10 0.15 0.770">
      <freejoint name="item0_joint"/>
      <geom name="item0" class="item"/>
    </body>
    <body name="item1" pos="0.20 0.15 0.770">
      <freejoint name="item1_joint"/>
      <geom name="item1" class="item"/>
    </body>
    <body name="item2" pos="0.30 0.15 0.770">
      <freejoint name="item2_joint"/>
      <geom name="item2" class="item"/>
    </body>
    <body name="item3" pos="0.15 0.30 0.770">
      <freejoint name="item3_joint"/>
      <geom name="item3" class="item"/>
    </body>
    <body name="item4" pos="0.35 0.30 0.770">
      <freejoint name="item4_joint"/>
      <geom name="item4" class="item"/>
    </body>
  </worldbody>
</mujoco>
