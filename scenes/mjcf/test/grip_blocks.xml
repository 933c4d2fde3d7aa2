<!--
  Test-only scene for `cargo run -p calibrate -- grip` (scenes/calibrate/src/grip.rs): the robot scene plus five
  fixed blocks (bodies without joints, so welded to the world), 2 to 6 cm wide along world y, 20 cm above the
  table in the right arm's half, 0.70 m (the 2 cm block) to 0.31 m (the 6 cm block) from the right base.
  The tool puts the right arm over each block in turn with the executor's IK (pointing down, fingers opening
  along world y), either with RLBench's tip `right_tip` on the block's centre or with the pads' midpoint there
  (2 mm apart along the opening axis), commands the gripper closed (ctrl 0) and reads the contact forces
  between each finger and the block. The blocks are 0.1 m apart in x, farther than the hand reaches sideways
  (its 0.0315 m half depth), so only the block being gripped is touched.
-->
<mujoco model="grip_blocks">
  <include file="../bimanual_panda.xml"/>

  <asset>
    <material name="grip_block" rgba="0.8 0.35 0.2 1"/>
  </asset>

  <worldbody>
    <body name="grip_block_20mm" pos="0.10 -0.15 0.95">
      <geom name="grip_block_20mm" type="box" size="0.015 0.010 0.02" material="grip_block"/>
    </body>
    <body name="grip_block_30mm" pos="0.20 -0.15 0.95">
      <geom name="grip_block_30mm" type="box" size="0.015 0.015 0.02" material="grip_block"/>
    </body>
    <body name="grip_block_40mm" pos="0.30 -0.15 0.95">
      <geom name="grip_block_40mm" type="box" size="0.015 0.020 0.02" material="grip_block"/>
    </body>
    <body name="grip_block_50mm" pos="0.40 -0.15 0.95">
      <geom name="grip_block_50mm" type="box" size="0.015 0.025 0.02" material="grip_block"/>
    </body>
    <body name="grip_block_60mm" pos="0.50 -0.15 0.95">
      <geom name="grip_block_60mm" type="box" size="0.015 0.030 0.02" material="grip_block"/>
    </body>
  </worldbody>
</mujoco>
