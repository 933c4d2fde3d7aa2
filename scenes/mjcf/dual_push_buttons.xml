<!--
  dual_push_buttons.xml: PerAct2 bimanual_dual_push_buttons in MuJoCo.
  Three buttons, each a base block 0.1 x 0.1 x 0.021 m (its colour is the variation) carrying a cap
  (the Ø0.056 x 0.01 wrap with the Ø0.056 x 0.0017 top plate on it, both red) on a prismatic joint
  with 0.01 m of travel. button0 is the right arm's, button1 the left arm's, button2 a distractor.
  Success (task code): button0's joint moves more than 1 mm, and button1's too, not before button0's.
  RLBench's buttons are static; here each base is a heavy free body resting on the table, so that the
  task code can place it (free joints button<i>_free, in file order after the arms' 18 qpos; the
  joints button<i>_joint follow each free joint).
-->
<mujoco model="dual_push_buttons">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="button_base" rgba="0.5 0.5 0.5 1"/>
    <material name="button_red" rgba="1 0 0 1"/>
  </asset>

  <default>
    <default class="button_travel">
      <!-- 0.01 m of travel below the rest position 0. The spring is preloaded (springref 3 mm above
           the upper stop), so the cap rests against the stop under its own weight (0.2 N) and needs
           0.6 N to start moving and 2.6 N at the bottom: a light press, far below what an arm pushes.
           The stiff limit (solreflimit 5 ms) keeps the preloaded cap within 0.1 mm of 0, well inside the
           1 mm that counts as pressed. -->
      <joint type="slide" axis="0 0 1" range="-0.01 0" stiffness="200" springref="0.003" damping="2"
             armature="0.001" solreflimit="0.005 1"/>
    </default>
    <default class="button_wrap">
      <!-- Cap bodies sit 0.01 above the base top (the travel); parent-child contacts are filtered, so
           the cap passes into its base only as far as the joint limit allows. -->
      <geom type="cylinder" size="0.028 0.005" pos="0 0 0.015" mass="0.015" material="button_red"/>
    </default>
    <default class="button_plate">
      <geom type="cylinder" size="0.028 0.00085" pos="0 0 0.02085" mass="0.005" material="button_red"/>
    </default>
    <default class="button_stem">
      <!-- Visual only: fills the travel gap between base and cap. -->
      <geom type="cylinder" size="0.02 0.005" pos="0 0 0.005" contype="0" conaffinity="0" density="0"
            rgba="0.2 0.2 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <body name="button0" pos="0.25 -0.2 0.7625">
      <freejoint name="button0_free"/>
      <geom name="button0_base" type="box" size="0.05 0.05 0.0105" mass="1" material="button_base"/>
      <body name="button0_cap" pos="0 0 0.0105">
        <joint name="button0_joint" class="button_travel"/>
        <geom name="button0_stem" class="button_stem"/>
        <geom name="button0_wrap" class="button_wrap"/>
        <geom name="button0_plate" class="button_plate"/>
      </body>
    </body>
    <body name="button1" pos="0.25 0.225 0.7625">
      <freejoint name="button1_free"/>
      <geom name="button1_base" type="box" size="0.05 0.05 0.0105" mass="1" material="button_base"/>
      <body name="button1_cap" pos="0 0 0.0105">
        <joint name="button1_joint" class="button_travel"/>
        <geom name="button1_stem" class="button_stem"/>
        <geom name="button1_wrap" class="button_wrap"/>
        <geom name="button1_plate" class="button_plate"/>
      </body>
    </body>
    <body name="button2" pos="0.4 0.0 0.7625">
      <freejoint name="button2_free"/>
      <geom name="button2_base" type="box" size="0.05 0.05 0.0105" mass="1" material="button_base"/>
      <body name="button2_cap" pos="0 0 0.0105">
        <joint name="button2_joint" class="button_travel"/>
        <geom name="button2_stem" class="button_stem"/>
        <geom name="button2_wrap" class="button_wrap"/>
        <geom name="button2_plate" class="button_plate"/>
      </body>
    </body>
  </worldbody>
</mujoco>
