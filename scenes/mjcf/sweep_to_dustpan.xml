<!--
  sweep_to_dustpan.xml: PerAct2 bimanual_sweep_to_dustpan in MuJoCo.  A static workspace: the task root
  stays at (0.25, 0, 0.752), yaw 0, and only the dirt is placed each episode.  Root-frame numbers [TTM]
  below are world minus (0.25, 0, 0.752).
  Broom [TTM `broom`, graspable]: a 0.0112 x 0.0112 x 0.60 m stick and a 0.2625 x 0.0375 x 0.0375 m
  head, 0.445 kg (ttm masses: stick 0.076, head 0.369), centre at root (-0.1708, 0.2179, 0.2972), the
  stick leaning 23.9 deg from vertical with its top toward +y, onto `broom_holder`.  The head is fixed
  to the stick turned by the same 23.9 deg, so it lies flat on the table while the stick leans
  [INFERRED: the ttm's head is part of one compound shape whose visual mesh we cannot read; a broom
  held at that lean sweeps with a flat head in PerAct2's demonstration, whose waypoints keep the
  grasp's -20 deg pitch all the way].  The broom's pose below is where it comes to rest (its CoM lies
  just beyond the head's back edge, so it tips 2 deg further until the stick meets the holder's top
  edge); measured by settling the model pose for 2 s [CHOICE].
  Head friction 0.3 with priority 1 over the table's 1.0 [CHOICE]: the joint-space path between
  keyposes can bring the head down onto the table for a moment; a low friction lets it slide instead
  of snagging and twisting in the grip.
  broom_holder [TTM]: a 0.1 x 0.1 x 0.5 m box (5 kg) at (-0.175, 0.376, 0.248).  Static here
  [CHOICE: PerAct2's is dynamic, but nothing but the leaning broom touches it].
  Dustpan [TTM `Dustpan_3/4/5`, graspable, static and non-respondable]: a pan 0.274 x 0.218 x 0.089 at
  (-0.0008, -0.3263, 0.0483) (y -0.435..-0.217) and a 0.596 m handle standing at (0.0095, -0.3551).
  Kept visual as in PerAct2 (contype/conaffinity 0: the dirt slides through it onto the table); a free
  body that gravcomp keeps in place (nothing touches it), so that the rlbench grasp mode can carry it,
  and the sensor on it, as RLBench carries an attached object.  Its mass, 0.42 kg, is the ttm's.
  success [TTM]: a box sensor 0.25 (x) x 0.15 (y), 0.05 up from -0.002, on the dustpan at (0, -0.30):
  x -0.125..0.125, y -0.375..-0.225, world z 0.750..0.800.  Success (task code): every dirt piece
  overlaps it (RLBench's five DetectedConditions).
  Dirt [TTM dirt0..4]: 0.01 m cubes; the ttm's mass, 4.9e-7 kg, is a placeholder: here 0.002 kg, a
  1 cm grit of density 2 g/cm3 [CHOICE].  Cubes do not roll (mujoco_notes.md 2: spheres roll away
  unless condim 6).  Sampled by the task code in `dirt_boundary` (0.1935 x 0.2712 at (0, -0.05)).
  qpos: broom_joint 18-24, dustpan_joint 25-31, dirt0_joint..dirt4_joint 32-66.
-->
<mujoco model="sweep_to_dustpan">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="broom_stick" rgba="0.55 0.35 0.18 1"/>
    <material name="broom_head" rgba="0.20 0.45 0.75 1"/>
    <material name="holder" rgba="0.45 0.45 0.48 1"/>
    <material name="dustpan" rgba="0.85 0.75 0.20 1"/>
    <material name="dirt" rgba="0.30 0.22 0.12 1"/>
  </asset>

  <default>
    <default class="dirt">
      <geom type="box" size="0.005 0.005 0.005" mass="0.002" material="dirt"/>
    </default>
    <default class="dustpan">
      <geom type="box" contype="0" conaffinity="0" material="dustpan"/>
    </default>
  </default>

  <worldbody>
    <geom name="broom_holder" type="box" size="0.05 0.05 0.25" pos="0.075 0.376 1.000" material="holder"/>

    <body name="broom" pos="0.0792 0.2243 1.0466" quat="0.976029 -0.217638 0 0">
      <freejoint name="broom_joint"/>
      <geom name="broom_stick" type="box" size="0.0056 0.0056 0.3" mass="0.076" material="broom_stick"/>
      <!-- The head's centre 0.0188 above the table, below the stick's lower end; in the broom's frame:
           R(-23.9 about x)^T (0, -0.1216, -0.2742 - 0.0062) = (0, -0.0037, -0.3053). -->
      <geom name="broom_head" type="box" size="0.13125 0.01875 0.01875" pos="0 0.0025 -0.3055" euler="0.41713 0 0"
            mass="0.369" friction="0.3 0.005 0.0001" priority="1" material="broom_head"/>
      <!-- The head's centre, for the expert (it moves the broom by where its head is). -->
      <site name="broom_head" pos="0 0.0025 -0.3055" class="marker" size="0.003"/>
    </body>

    <body name="dustpan" pos="0.2492 -0.3263 0.752" gravcomp="1">
      <freejoint name="dustpan_joint"/>
      <geom name="dustpan_bottom" class="dustpan" size="0.137 0.109 0.001" pos="0 0 0.001" mass="0.15"/>
      <geom name="dustpan_back" class="dustpan" size="0.137 0.002 0.0445" pos="0 -0.107 0.0445" mass="0.05"/>
      <geom name="dustpan_side0" class="dustpan" size="0.002 0.109 0.0445" pos="-0.135 0 0.0445" mass="0.03"/>
      <geom name="dustpan_side1" class="dustpan" size="0.002 0.109 0.0445" pos="0.135 0 0.0445" mass="0.03"/>
      <geom name="dustpan_handle" class="dustpan" type="cylinder" size="0.01 0.298" pos="0.0103 -0.0288 0.3323" mass="0.16"/>
      <geom name="success" type="box" size="0.125 0.075 0.025" pos="0.0008 0.0263 0.023" contype="0" conaffinity="0"
            group="5" density="0" rgba="0 0 0 0"/>
    </body>

    <body name="dirt0" pos="0.30 -0.10 0.755"><freejoint name="dirt0_joint"/><geom name="dirt0" class="dirt"/></body>
    <body name="dirt1" pos="0.325 -0.10 0.755"><freejoint name="dirt1_joint"/><geom name="dirt1" class="dirt"/></body>
    <body name="dirt2" pos="0.30 -0.15 0.755"><freejoint name="dirt2_joint"/><geom name="dirt2" class="dirt"/></body>
    <body name="dirt3" pos="0.30 -0.05 0.755"><freejoint name="dirt3_joint"/><geom name="dirt3" class="dirt"/></body>
    <body name="dirt4" pos="0.25 -0.175 0.755"><freejoint name="dirt4_joint"/><geom name="dirt4" class="dirt"/></body>
  </worldbody>
</mujoco>
