<!--
  Test-only scene for the depth-corruption tests (harness/tests/depth.rs): lift_ball plus two geoms tagged
  for material-dependent depth dropout. The tag is the material name's prefix: `reflective...` or
  `transparent...` (see policy/depth). Both sit on the table where the front and overhead cameras see them past the arms at home.
-->
<mujoco model="depth_materials">
  <include file="../lift_ball.xml"/>

  <asset>
    <material name="reflective_metal" rgba="0.75 0.76 0.78 1" specular="1" shininess="1"/>
    <material name="transparent_glass" rgba="0.7 0.85 0.9 0.35"/>
  </asset>

  <worldbody>
    <geom name="metal_plate" type="box" size="0.09 0.09 0.004" pos="0.30 0.30 0.754" material="reflective_metal"/>
    <geom name="glass_box" type="box" size="0.04 0.04 0.06" pos="0.48 -0.22 0.810" material="transparent_glass"/>
  </worldbody>
</mujoco>
