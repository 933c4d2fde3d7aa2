<!--
  lift_tray.xml: PerAct2 bimanual_lift_tray in MuJoCo.
  Tray: plate 0.21 (x) x 0.36 (y) x 0.006 m, 0.45 kg (RLBench ttm), long axis along the task
  root's y, its centre 0.11 m above the table, resting on 2 x 4 posts of diameter 0.009 m.
  Item: a 0.04 m cube (0.064 kg, as the 0.04 cubes of the other tasks) at the tray centre.
  Not graspable in RLBench (the tray is held by contact alone), so here too only friction holds it:
  each gripper pinches one short end of the plate between its pads.
  Not in the reference: the posts' layout, what they stand on, and what makes up the height between
  their 0.054 m length [TTM] and the tray's 0.11.  Here the posts reach the tray (0.103 m) from a thin
  base plate, all one free body `stand` (so the task code can place it with the task root); they sit
  at x +-0.07, y +-0.045 and +-0.13 in the tray's frame, 0.05 m in from its ends, so that the lower
  fingers pass under the ends without touching them.
  Nominal pose (task root at (0.25, 0, 0.752), yaw 0): tray centre at PerAct2's offset from the root,
  (0.2465, 0.0563, 0.860), the stand under it on the table top (0.750), the item on the tray's centre.
  qpos: stand_joint 18-24, tray_joint 25-31, item_joint 32-38 (x y z qw qx qy qz each).
  Success (task code): tray and item origins at world z >= 1.2, tray held by both grippers.
-->
<mujoco model="lift_tray">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="stand" rgba="0.55 0.55 0.58 1"/>
    <material name="tray" rgba="0.80 0.78 0.70 1"/>
  </asset>

  <worldbody>
    <!-- Stand: 1 kg so the fingers brushing a post do not shove it. Base 0.004 thick; the posts are
         capsules whose rounded tops (0.107 above the table) carry the tray's underside: one contact per
         post, where flat-topped cylinders give four each (40 contacts in the resting scene instead of 16,
         123 instead of 72 us per step). -->
    <body name="stand" pos="0.2465 0.0563 0.750">
      <freejoint name="stand_joint"/>
      <geom name="stand_base" type="box" size="0.09 0.14 0.002" pos="0 0 0.002" mass="0.6" material="stand"/>
      <geom name="post0" type="capsule" size="0.0045" fromto="-0.07 -0.13 0.0085 -0.07 -0.13 0.1025" mass="0.05" material="stand"/>
      <geom name="post1" type="capsule" size="0.0045" fromto="-0.07 -0.045 0.0085 -0.07 -0.045 0.1025" mass="0.05" material="stand"/>
      <geom name="post2" type="capsule" size="0.0045" fromto="-0.07 0.045 0.0085 -0.07 0.045 0.1025" mass="0.05" material="stand"/>
      <geom name="post3" type="capsule" size="0.0045" fromto="-0.07 0.13 0.0085 -0.07 0.13 0.1025" mass="0.05" material="stand"/>
      <geom name="post4" type="capsule" size="0.0045" fromto="0.07 -0.13 0.0085 0.07 -0.13 0.1025" mass="0.05" material="stand"/>
      <geom name="post5" type="capsule" size="0.0045" fromto="0.07 -0.045 0.0085 0.07 -0.045 0.1025" mass="0.05" material="stand"/>
      <geom name="post6" type="capsule" size="0.0045" fromto="0.07 0.045 0.0085 0.07 0.045 0.1025" mass="0.05" material="stand"/>
      <geom name="post7" type="capsule" size="0.0045" fromto="0.07 0.13 0.0085 0.07 0.13 0.1025" mass="0.05" material="stand"/>
    </body>
    <body name="tray" pos="0.2465 0.0563 0.860">
      <freejoint name="tray_joint"/>
      <!-- condim 4 and friction 1.0 as the other task objects; the pads' 1.8 wins at the grip. -->
      <geom name="tray" type="box" size="0.105 0.18 0.003" mass="0.45" friction="1.0 0.02 0.0001" condim="4"
            material="tray"/>
    </body>
    <body name="item" pos="0.2465 0.0563 0.883">
      <freejoint name="item_joint"/>
      <geom name="item" type="box" size="0.02 0.02 0.02" mass="0.064" friction="1.0 0.02 0.0001" condim="4"
            rgba="0.85 0.2 0.2 1"/>
    </body>
  </worldbody>
</mujoco>
