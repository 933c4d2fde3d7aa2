<!--
  Test-only scene (scenes/robot/tests/grasp.rs, tasks/tests/conditions.rs): the robot, a 4 cm cube on the
  table in the right arm's reach, and a detection volume of RLBench's kind (a group-5 box geom that never
  collides or renders) with a second cube to probe its edges.
-->
<mujoco model="grasp_cube">
  <include file="../bimanual_panda.xml"/>
  <asset>
    <material name="cube" rgba="0.8 0.2 0.2 1"/>
  </asset>
  <worldbody>
    <body name="cube" pos="0.35 -0.25 0.77">
      <freejoint name="cube_joint"/>
      <geom name="cube" type="box" size="0.02 0.02 0.02" mass="0.064" material="cube"/>
    </body>
    <body name="sensor" pos="0.25 0.30 0.80">
      <geom name="sensor" type="box" size="0.05 0.05 0.01" contype="0" conaffinity="0" group="5" rgba="0 0 0 0"/>
    </body>
    <body name="probe" pos="0.25 0.30 1.2">
      <freejoint name="probe_joint"/>
      <geom name="probe" type="box" size="0.02 0.02 0.02" mass="0.064" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
