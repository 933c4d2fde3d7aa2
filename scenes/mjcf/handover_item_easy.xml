<!--
  handover_item_easy.xml: PerAct2 bimanual_handover_item_easy in MuJoCo.
  One red cuboid 0.04 x 0.04 x 0.08 m (0.128 kg, RLBench ttm) standing upright, nominally at
  task-root offset (0, 0.225) = world (0.25, 0.225), its centre at 0.790 on the table top (0.750).
  RLBench places the item's plane (the task's boundary root) at random about the workspace centre
  with yaw +-22.5 deg; the handover waypoints stay fixed.  The task code places the item through its free joint `item_joint` (qpos 18-24).
  Success (task code): item held by the right gripper, not by the left, centre at world z >= 0.8.
-->
<mujoco model="handover_item_easy">
  <include file="bimanual_panda.xml"/>

  <worldbody>
    <body name="item" pos="0.25 0.225 0.790">
      <freejoint name="item_joint"/>
      <!-- friction and condim as handover_item's cubes -->
      <geom name="item" type="box" size="0.02 0.02 0.04" mass="0.128" friction="1.0 0.02 0.0001" condim="4" solref="0.004 1" solimp="0.99 0.999 0.001" solmix="100"
            rgba="1 0 0 1"/>
    </body>
  </worldbody>
</mujoco>
