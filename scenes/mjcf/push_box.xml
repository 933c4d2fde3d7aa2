<!--
  push_box.xml: PerAct2 bimanual_push_box in MuJoCo.
  Box 0.384 (x) x 0.192 (y) x 0.128 m at task-root offset (-0.008, -0.22), resting on the table;
  red target area 0.333 x 0.198 m at (0.013, 0.296). Success (task code): the target's centre lies
  under the box's bottom face (RLBench's proximity sensor at the target centre detects the box).
  The task code places both through their free joints at reset:
    box_joint    qpos[18:25], qvel[18:24]
    target_joint qpos[25:32], qvel[24:30]
-->
<mujoco model="push_box">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="box" rgba="0.58 0.44 0.30 1"/>
    <material name="target" rgba="0.9 0.05 0.05 1"/>
  </asset>

  <worldbody>
    <body name="box" pos="0.242 -0.22 0.814">
      <freejoint name="box_joint"/>
      <!-- mass 5 kg: the ttm's mass field reads 50, which two 87 N·m Pandas pushing at arm's length
           could not move against table friction (and which no box this size weighs); 5 kg still needs
           both arms (about 20 N of push). friction 0.4 with priority 1: MuJoCo would otherwise take the
           table's 1.0 (max rule), and at 1.0 a push at the hands' height (up to the box's top edge)
           tips the box over its front edge (tipping needs mu > half-depth / push height = 0.096 / 0.128). -->
      <geom name="box" type="box" size="0.192 0.096 0.064" mass="5" friction="0.4 0.005 0.0001"
            priority="1" material="box"/>
    </body>
    <!-- The target is a marker, not an obstacle: no contacts, and gravcomp on a massless-looking
         free body keeps it exactly where the task places it (nothing else acts on it). -->
    <body name="target" pos="0.263 0.296 0.7505" gravcomp="1">
      <freejoint name="target_joint"/>
      <geom name="target" type="box" size="0.1665 0.099 0.0005" mass="0.01" contype="0" conaffinity="0"
            material="target"/>
      <!-- RLBench's success sensor `success0` [TTM]: a 0.10 x 0.10 box, z -0.0051..+0.0049 about the task
           root (0.752), at the target's centre: the task succeeds when any part of the box overlaps it
           (its bottom face, once the box's leading edge is within 5 cm of the target's centre).  Group 5:
           never rendered, never collides. -->
      <geom name="success0" type="box" size="0.05 0.05 0.005" pos="0 0 0.0014" contype="0" conaffinity="0"
            group="5" density="0" rgba="0 0 0 0"/>
    </body>
  </worldbody>
</mujoco>
