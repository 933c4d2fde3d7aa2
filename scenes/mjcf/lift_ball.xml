<!--
  lift_ball.xml: PerAct2 bimanual_lift_ball in MuJoCo.
  Ball: sphere of diameter 0.30 m, mass 1 kg (RLBench ttm), nominally at task-root offset
  (-0.025, -0.05) = world (0.225, -0.05), its centre at 0.900 resting on the table top (z 0.750;
  the task root is at 0.752).
  Not graspable in RLBench: it is lifted only by squeezing it between the two grippers, so
  here too it is held by contact friction only (no welds).
  Success (task code): ball centre z >= 0.95 (world).
  The harness randomises the pose at reset through the free joint `ball_joint`
  (qpos[18:25] = x y z qw qx qy qz, qvel[18:24]).
-->
<mujoco model="lift_ball">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="ball" rgba="0.15 0.45 0.85 1"/>
  </asset>

  <worldbody>
    <body name="ball" pos="0.225 -0.05 0.900">
      <freejoint name="ball_joint"/>
      <!-- friction 1.0 (combined with the pads' 1.8 MuJoCo takes the max); condim 4 adds torsional
           friction so the ball does not spin about the axis between the two contacts.
           solref 0.01 keeps the squeeze contact stiff enough that a few mm of penetration
           carries the grip force; solimp as MuJoCo's default. -->
      <geom name="ball" type="sphere" size="0.15" mass="1" material="ball"
            friction="1.0 0.02 0.0001" condim="4" solref="0.01 1"/>
      <site name="ball_center" size="0.01" rgba="1 1 0 1" group="4"/>
    </body>
  </worldbody>
</mujoco>
