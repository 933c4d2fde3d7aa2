<!--
  straighten_rope.xml: PerAct2 bimanual_straighten_rope in MuJoCo.
  Rope [TTM]: 18 links (`head`, Cylinder1..16, `tail`), cylinders of 0.010 diameter x 0.020 m, centres
  0.0226 m apart (2.6 mm gaps), joined by 17 free spherical joints: centre-to-centre length 0.389 m;
  links 0.0251 kg each, the tail link 0.00157 kg (the ttm's masses), 0.43 kg in all.
  Success sensors [TTM]: `success_head` and `success_tail`, boxes 0.10 (x) x 0.06 (y) x 0.02 m (z from
  -0.002 to 0.018 about the task root, i.e. world 0.750..0.770) at root (-0.127, -0.293) and
  (-0.127, 0.095), 0.388 m apart; green marker planes 0.10 x 0.05 (`head_target`, `head_tail`) at the
  same centres.  Success (task code): any part of the head link overlaps success_head and any part of
  the tail link overlaps success_tail (RLBench's two DetectedConditions).  Nothing is graspable in RLBench
  (the rope is pinched by friction).

  Rope model [CHOICE, measured]: a chain of 18 capsules on 17 ball joints, PerAct2's own structure (rigid
  links on free spherical joints, no bending stiffness), rather than a 1-D flexcomp.  Measured on this
  scene on 4.0.1 (/tmp bench on a loaded 2-core box, the bare arms at 45 us per step there):
    capsule chain, 18 links rooted at its end link    527 us/step  (nv 75)
    capsule chain, 18 links rooted at its middle link 306 us/step  (nv 75)
    flexcomp dim 1, 19 points, edge equality          184 us/step  (nv 75)
  The flex is cheaper, but (1) PerAct2's rope has no bending stiffness either, so the flex buys no more
  faithful bending (its bending needs integrator="discrete", which the arms' servos are not tuned for);
  (2) RLBench's success test is a DetectedCondition on the `head` and `tail` *shapes*: with links they are
  geoms here and the project's `Detected` (signed geom distance to the sensor box) applies unchanged, where
  a flex has no geoms to measure; (3) pads pinch a 2 cm rigid link like every other object of the port.
  The tree is rooted at the middle link (free joint on rope9, two branches of 8 and 9), which halves the
  chain's depth and measured 1.7x cheaper than rooting it at an end.
  Links are capsules of radius 0.005 whose overall length is the pitch (0.0226): the links touch end to
  end, where PerAct2's cylinders leave 2.6 mm gaps, and a capsule lies on the table with 1-2 contacts
  where a cylinder has up to 4.  Rope-rope contacts are off (contype 8, conaffinity 1|2|4: the table and
  objects (1), the left arm (2) and the right arm (4) still touch the rope; 8&7 = 0 between links).
  Joint damping 0.002 N m s/rad and armature 2e-6 kg m2 [CHOICE]: enough to stop a link ringing after a
  drag, small beside the drag forces (the rope still lies where it is dragged within a few millimetres).
  Friction 0.5 with priority 1 over the table's 1.0 and the pads' 1.8 [CHOICE: CoppeliaSim's default
  friction for a shape is 0.5; the pads still hold a link with 100 N x 0.5 per pad against ~2 N of drag].
  The task code writes the curve at reset: the root link's free joint and every ball joint.
  qpos: rope_joint 18-24, then the ball joints (4 each) in tree order; targets_joint after them.
-->
<mujoco model="straighten_rope">
  <include file="bimanual_panda.xml"/>

  <asset>
    <material name="rope" rgba="0.85 0.55 0.20 1"/>
    <material name="rope_end" rgba="0.70 0.20 0.15 1"/>
    <material name="target_green" rgba="0.10 0.75 0.20 1"/>
  </asset>

  <default>
    <default class="rope">
      <geom type="capsule" fromto="-0.0063 0 0 0.0063 0 0" size="0.005" contype="8" conaffinity="7" condim="3"
            friction="0.5 0.005 0.0001" priority="1" material="rope"/>
      <joint type="ball" damping="0.002" armature="2e-6"/>
    </default>
  </default>

  <worldbody>
    <!-- The rope, compiled straight along +x (head at -x); the task code lays it in its curve. -->
    <body name="rope9" pos="0.150 -0.0137 0.755">
      <freejoint name="rope_joint"/>
      <geom name="cylinder9" class="rope" mass="0.0251"/>
      <body name="rope8" pos="-0.0226 0 0">
        <joint name="rope_ball8" class="rope" pos="0.0113 0 0"/>
        <geom name="cylinder8" class="rope" mass="0.0251"/>
        <body name="rope7" pos="-0.0226 0 0">
          <joint name="rope_ball7" class="rope" pos="0.0113 0 0"/>
          <geom name="cylinder7" class="rope" mass="0.0251"/>
          <body name="rope6" pos="-0.0226 0 0">
            <joint name="rope_ball6" class="rope" pos="0.0113 0 0"/>
            <geom name="cylinder6" class="rope" mass="0.0251"/>
            <body name="rope5" pos="-0.0226 0 0">
              <joint name="rope_ball5" class="rope" pos="0.0113 0 0"/>
              <geom name="cylinder5" class="rope" mass="0.0251"/>
              <body name="rope4" pos="-0.0226 0 0">
                <joint name="rope_ball4" class="rope" pos="0.0113 0 0"/>
                <geom name="cylinder4" class="rope" mass="0.0251"/>
                <body name="rope3" pos="-0.0226 0 0">
                  <joint name="rope_ball3" class="rope" pos="0.0113 0 0"/>
                  <geom name="cylinder3" class="rope" mass="0.0251"/>
                  <body name="rope2" pos="-0.0226 0 0">
                    <joint name="rope_ball2" class="rope" pos="0.0113 0 0"/>
                    <geom name="cylinder2" class="rope" mass="0.0251"/>
                    <body name="rope1" pos="-0.0226 0 0">
                      <joint name="rope_ball1" class="rope" pos="0.0113 0 0"/>
                      <geom name="cylinder1" class="rope" mass="0.0251"/>
                      <body name="rope0" pos="-0.0226 0 0">
                        <joint name="rope_ball0" class="rope" pos="0.0113 0 0"/>
                        <geom name="head" class="rope" material="rope_end" mass="0.0251"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="rope10" pos="0.0226 0 0">
        <joint name="rope_ball10" class="rope" pos="-0.0113 0 0"/>
        <geom name="cylinder10" class="rope" mass="0.0251"/>
        <body name="rope11" pos="0.0226 0 0">
          <joint name="rope_ball11" class="rope" pos="-0.0113 0 0"/>
          <geom name="cylinder11" class="rope" mass="0.0251"/>
          <body name="rope12" pos="0.0226 0 0">
            <joint name="rope_ball12" class="rope" pos="-0.0113 0 0"/>
            <geom name="cylinder12" class="rope" mass="0.0251"/>
            <body name="rope13" pos="0.0226 0 0">
              <joint name="rope_ball13" class="rope" pos="-0.0113 0 0"/>
              <geom name="cylinder13" class="rope" mass="0.0251"/>
              <body name="rope14" pos="0.0226 0 0">
                <joint name="rope_ball14" class="rope" pos="-0.0113 0 0"/>
                <geom name="cylinder14" class="rope" mass="0.0251"/>
                <body name="rope15" pos="0.0226 0 0">
                  <joint name="rope_ball15" class="rope" pos="-0.0113 0 0"/>
                  <geom name="cylinder15" class="rope" mass="0.0251"/>
                  <body name="rope16" pos="0.0226 0 0">
                    <joint name="rope_ball16" class="rope" pos="-0.0113 0 0"/>
                    <geom name="cylinder16" class="rope" mass="0.0251"/>
                    <body name="rope17" pos="0.0226 0 0">
                      <joint name="rope_ball17" class="rope" pos="-0.0113 0 0"/>
                      <geom name="tail" class="rope" material="rope_end" mass="0.00157"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <!-- The sensors and markers move with the task root: a contact-free free body that gravcomp keeps
         exactly where the task places it (as push_box's target).  Frame: the task root, at the table top. -->
    <body name="targets" pos="0.25 0 0.750" gravcomp="1">
      <freejoint name="targets_joint"/>
      <geom name="head_target" type="box" size="0.05 0.025 0.0001" pos="-0.127 -0.293 0.0001" mass="0.005"
            contype="0" conaffinity="0" material="target_green"/>
      <geom name="head_tail" type="box" size="0.05 0.025 0.0001" pos="-0.127 0.095 0.0001" mass="0.005"
            contype="0" conaffinity="0" material="target_green"/>
      <geom name="success_head" type="box" size="0.05 0.03 0.01" pos="-0.127 -0.293 0.010" contype="0"
            conaffinity="0" group="5" density="0" rgba="0 0 0 0"/>
      <geom name="success_tail" type="box" size="0.05 0.03 0.01" pos="-0.127 0.095 0.010" contype="0"
            conaffinity="0" group="5" density="0" rgba="0 0 0 0"/>
    </body>
  </worldbody>
</mujoco>
