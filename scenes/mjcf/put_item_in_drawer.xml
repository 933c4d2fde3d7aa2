<!--
  put_item_in_drawer.xml: PerAct2 bimanual_put_item_in_drawer in MuJoCo, written from primitives with the
  numbers of PerAct2's model ([TTM]: RLBench's rlbench/task_ttms/bimanual_put_item_in_drawer.ttm) and its
  task code (rlbench/bimanual_tasks/bimanual_put_item_in_drawer.py), markusgrotz/RLBench@8af748c5.  Every coordinate below is in the task-root frame: the body
  `chest` is the task root (world (0.25, 0, 0.752) at yaw 0, 2 mm above the table top), and the task code
  places it (free joint `chest_joint`) with the root's sampled pose.
  Chest [TTM drawer_frame, drawer_legs]: a shell of 5 plates 7.5 mm thick, open toward +y (toward the left
  arm), outer box x [-0.166, 0.216], y [-0.439, -0.061], z [0.089, 0.466], on four legs down to the table.
  Drawers [TTM drawer_{bottom,middle,top}, drawer_joint_*]: open boxes 0.366 x 0.356 x 0.118 (walls 7 mm;
  the model's 0.3675 less 1.5 mm so they fit the shell's 0.367 opening), 0.3375 kg, in the z bands
  [0.10, 0.218], [0.22, 0.338], [0.34, 0.458], front faces at y -0.049; each on a prismatic joint along +y,
  range 0 .. 0.30 m, passive, closed (0) at start.  Each carries a bar handle (Ø0.015 x 0.075 along x, its
  axis at y -0.0295, where PerAct2's grasp waypoint1 puts the tip, and 4.4 mm above the drawer's middle, as
  the waypoint anchors at z 0.1633 / 0.2834 / 0.4034 are) on two stand-offs, a site `handle_<opt>` at the
  bar's centre (x along the bar, y the pull direction: what the expert grasps by), and its success sensor.
  Success sensors [TTM success_{bottom,middle,top}]: children of their drawers (they move with them), boxes
  0.30 x 0.30 with a range of 0.075 up from z 0.1095 / 0.2595 / 0.354, centred at (0.025, -0.227)
  (-0.2275 for the top one): group-5 geoms that never collide or render.
  Item [TTM item]: a 0.04 m cube, 0.064 kg, on the chest's top at (0.05, -0.15) (the model has it 3 mm
  above the top, at 0.489; here it rests on it, 0.486).
  qpos: chest_joint 18-24, drawer_joint_bottom 25, drawer_joint_middle 26, drawer_joint_top 27,
  item_joint 28-34.
  Success (task code): the item detected in the chosen drawer's sensor.
-->
<mujoco model="put_item_in_drawer">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="chest" rgba="0.55 0.38 0.22 1"/>
    <material name="drawer" rgba="0.78 0.62 0.42 1"/>
    <material name="handle" rgba="0.70 0.70 0.72 1"/>
  </asset>

  <default>
    <!-- The chest is static in RLBench.  Here it is a free body (so that the task code can place it) of
         40 kg [CHOICE]: a pull that strays from the drawer's axis pushes on the chest through the slide,
         and a position-controlled Panda can push with some 100 N before its grip slips; 40 kg on the
         table's friction (1.0) needs about 390 N to slide and far more to tip. -->
    <default class="chest_plate">
      <geom type="box" mass="7.8" material="chest" friction="1 0.005 0.0001"/>
    </default>
    <default class="chest_leg">
      <geom type="box" size="0.0075 0.0075 0.0455" mass="0.4" material="chest"/>
    </default>
    <!-- Drawer joints [TTM]: prismatic along +y, 0 .. 0.30 m, passive (motor off: no actuator here).
         damping 8 N·s/m, frictionloss 1 N, armature 0.03 kg: mujoco_notes.md §3.3's recommended drawer
         values (damping 5-10, frictionloss 0.5-1, armature 0.01-0.05), with which a position-controlled
         Panda pulls a drawer by its handle 15 cm without slipping (about 2 N of passive force at 0.2 m/s)
         and a drawer that is bumped does not drift. -->
    <default class="drawer_slide">
      <joint type="slide" axis="0 1 0" range="0 0.30" limited="true" damping="8" frictionloss="1" armature="0.03"/>
    </default>
    <!-- The drawers' walls: 0.3375 kg per drawer [TTM], spread over floor (0.12), sides (2 x 0.05),
         back (0.05) and front (0.0675); the handle parts are light. -->
    <default class="drawer_wall">
      <geom type="box" material="drawer" friction="1 0.005 0.0001"/>
    </default>
    <default class="handle">
      <geom material="handle" friction="1 0.005 0.0001"/>
    </default>
    <default class="sensor">
      <geom type="box" contype="0" conaffinity="0" group="5" density="0" rgba="0 1 0 0"/>
    </default>
    <!-- The item: as handover_item's cubes (stiff contacts that win over the pads' softer ones). -->
    <default class="item">
      <geom type="box" size="0.02 0.02 0.02" mass="0.064" friction="1.0 0.02 0.0001" condim="4" solref="0.004 1" solimp="0.99 0.999 0.001" solmix="100" rgba="0.85 0.2 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <body name="chest" pos="0.25 0 0.752">
      <freejoint name="chest_joint"/>
      <!-- Legs [TTM drawer_legs: 0.015 x 0.015 x 0.093 under the shell]: from the table top (root z -0.002) to
           the shell's bottom (0.089), near the shell's corners (their places are not in the decoded model). -->
      <geom name="chest_leg0" class="chest_leg" pos="-0.146 -0.419 0.0435"/>
      <geom name="chest_leg1" class="chest_leg" pos="0.196 -0.419 0.0435"/>
      <geom name="chest_leg2" class="chest_leg" pos="-0.146 -0.081 0.0435"/>
      <geom name="chest_leg3" class="chest_leg" pos="0.196 -0.081 0.0435"/>
      <!-- The shell's five plates: bottom, top, the two sides, the back. -->
      <geom name="chest_bottom" class="chest_plate" size="0.191 0.189 0.00375" pos="0.025 -0.25 0.09275"/>
      <geom name="chest_top" class="chest_plate" size="0.191 0.189 0.00375" pos="0.025 -0.25 0.46225"/>
      <geom name="chest_side_neg" class="chest_plate" size="0.00375 0.189 0.181" pos="-0.16225 -0.25 0.2775"/>
      <geom name="chest_side_pos" class="chest_plate" size="0.00375 0.189 0.181" pos="0.21225 -0.25 0.2775"/>
      <geom name="chest_back" class="chest_plate" size="0.1835 0.00375 0.181" pos="0.025 -0.43525 0.2775"/>

      <!-- Each drawer's frame: at the middle of its box (x 0.025, y -0.227, z of its band's centre).  Drawers
           are children of the chest, so MuJoCo's parent-child filter keeps them from colliding with the
           shell they slide in; the item collides with both. -->
      <body name="drawer_bottom" pos="0.025 -0.227 0.159">
        <joint name="drawer_joint_bottom" class="drawer_slide"/>
        <geom name="drawer_bottom_floor" class="drawer_wall" size="0.183 0.178 0.0035" pos="0 0 -0.0555" mass="0.12"/>
        <geom name="drawer_bottom_side_neg" class="drawer_wall" size="0.0035 0.178 0.0555" pos="-0.1795 0 0.0035" mass="0.05"/>
        <geom name="drawer_bottom_side_pos" class="drawer_wall" size="0.0035 0.178 0.0555" pos="0.1795 0 0.0035" mass="0.05"/>
        <geom name="drawer_bottom_back" class="drawer_wall" size="0.176 0.0035 0.0555" pos="0 -0.1745 0.0035" mass="0.05"/>
        <geom name="drawer_bottom_front" class="drawer_wall" size="0.176 0.0035 0.0555" pos="0 0.1745 0.0035" mass="0.0675"/>
        <geom name="drawer_bottom_standoff_neg" class="handle" type="box" size="0.004 0.0065 0.004" pos="-0.03 0.1845 0.0044" mass="0.005"/>
        <geom name="drawer_bottom_standoff_pos" class="handle" type="box" size="0.004 0.0065 0.004" pos="0.03 0.1845 0.0044" mass="0.005"/>
        <geom name="handle_bottom" class="handle" type="cylinder" size="0.0075 0.0375" pos="0 0.1975 0.0044" euler="0 90 0" mass="0.01"/>
        <site name="handle_bottom" pos="0 0.1975 0.0044" group="4" size="0.004"/>
        <geom name="success_bottom" class="sensor" size="0.15 0.15 0.0375" pos="0.0001 0 -0.012"/>
      </body>
      <body name="drawer_middle" pos="0.025 -0.227 0.279">
        <joint name="drawer_joint_middle" class="drawer_slide"/>
        <geom name="drawer_middle_floor" class="drawer_wall" size="0.183 0.178 0.0035" pos="0 0 -0.0555" mass="0.12"/>
        <geom name="drawer_middle_side_neg" class="drawer_wall" size="0.0035 0.178 0.0555" pos="-0.1795 0 0.0035" mass="0.05"/>
        <geom name="drawer_middle_side_pos" class="drawer_wall" size="0.0035 0.178 0.0555" pos="0.1795 0 0.0035" mass="0.05"/>
        <geom name="drawer_middle_back" class="drawer_wall" size="0.176 0.0035 0.0555" pos="0 -0.1745 0.0035" mass="0.05"/>
        <geom name="drawer_middle_front" class="drawer_wall" size="0.176 0.0035 0.0555" pos="0 0.1745 0.0035" mass="0.0675"/>
        <geom name="drawer_middle_standoff_neg" class="handle" type="box" size="0.004 0.0065 0.004" pos="-0.03 0.1845 0.0044" mass="0.005"/>
        <geom name="drawer_middle_standoff_pos" class="handle" type="box" size="0.004 0.0065 0.004" pos="0.03 0.1845 0.0044" mass="0.005"/>
        <geom name="handle_middle" class="handle" type="cylinder" size="0.0075 0.0375" pos="0 0.1975 0.0044" euler="0 90 0" mass="0.01"/>
        <site name="handle_middle" pos="0 0.1975 0.0044" group="4" size="0.004"/>
        <geom name="success_middle" class="sensor" size="0.15 0.15 0.0375" pos="0 0 0.018"/>
      </body>
      <body name="drawer_top" pos="0.025 -0.227 0.399">
        <joint name="drawer_joint_top" class="drawer_slide"/>
        <geom name="drawer_top_floor" class="drawer_wall" size="0.183 0.178 0.0035" pos="0 0 -0.0555" mass="0.12"/>
        <geom name="drawer_top_side_neg" class="drawer_wall" size="0.0035 0.178 0.0555" pos="-0.1795 0 0.0035" mass="0.05"/>
        <geom name="drawer_top_side_pos" class="drawer_wall" size="0.0035 0.178 0.0555" pos="0.1795 0 0.0035" mass="0.05"/>
        <geom name="drawer_top_back" class="drawer_wall" size="0.176 0.0035 0.0555" pos="0 -0.1745 0.0035" mass="0.05"/>
        <geom name="drawer_top_front" class="drawer_wall" size="0.176 0.0035 0.0555" pos="0 0.1745 0.0035" mass="0.0675"/>
        <geom name="drawer_top_standoff_neg" class="handle" type="box" size="0.004 0.0065 0.004" pos="-0.03 0.1845 0.0044" mass="0.005"/>
        <geom name="drawer_top_standoff_pos" class="handle" type="box" size="0.004 0.0065 0.004" pos="0.03 0.1845 0.0044" mass="0.005"/>
        <geom name="handle_top" class="handle" type="cylinder" size="0.0075 0.0375" pos="0 0.1975 0.0044" euler="0 90 0" mass="0.01"/>
        <site name="handle_top" pos="0 0.1975 0.0044" group="4" size="0.004"/>
        <geom name="success_top" class="sensor" size="0.15 0.15 0.0375" pos="0 -0.0005 -0.0075"/>
      </body>
    </body>

    <body name="item" pos="0.30 -0.15 1.238">
      <freejoint name="item_joint"/>
      <geom name="item" class="item"/>
    </body>
  </worldbody>
</mujoco>
