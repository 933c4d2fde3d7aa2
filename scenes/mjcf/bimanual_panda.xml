<!--
  bimanual_panda.xml: shared scene for the MuJoCo port of the PerAct2 bimanual RLBench tasks.
  Task files include this file and add their objects in their own <worldbody>.

  Written from the Franka Panda kinematics as PerAct2's CoppeliaSim model has them (see below); geometry is
  primitive capsules/boxes/cylinders, no meshes.  Link masses are the published Panda link
  masses spread over the capsules (inertia derived from the geoms).  The two arm sections were
  emitted from one template and are identical except for the name prefix, the base pose and the
  collision bits (contype/conaffinity) that let each arm collide with the other: keep it that way when
  editing (scenes/calibrate's template test checks it).  See README.md in this directory for the rationale and the evidence.

  World frame: PerAct2's (rlbench/task_design_bimanual.ttt).  Task roots sit at (0.25, 0, 0.752); the
  table top is z = 0.7500 (x in [-0.50, 1.10], y in [-0.55, 0.55]).  The two Pandas stand on the table at
  opposite ends, facing each other across the task, as in PerAct2 (link0 frames read from a CoppeliaSim
  extraction of the scene, consistent with dual_panda.ttm: alinjar1996/3d_flowmatch_actor@e402a47
  mujoco_transfer/configs/peract2_scene.json; README.md, "Sources", S1):
    left  link0 (-0.2425672, 0.0222053, 0.7502148), yaw +5.000 deg (faces +x)
    right link0 ( 0.7920418, -0.2436097, 0.7502148), yaw 180 deg   (faces -x)
  The right gripper works the -y half of the task, the left gripper the +y half.
  Kinematic chain: the joint-to-joint transforms of PerAct2's CoppeliaSim Panda ("fixed_transforms" of
  alinjar1996/3d_flowmatch_actor@85c2b83 tests/fixtures/source_arm_kinematics.json, read from CoppeliaSim
  4.1): the published Panda's except link5, whose frame is turned 4.0 deg about joint 4 with the matching
  offset (-0.1086316, 0.3768960, -0.0002195).  The tool frame `<p>_tip` is RLBench's `Panda_*Arm_tip`: on
  joint 7's frame at (0.0014083, 0.0014173, 0.2169351), turned +135 deg about z.  Forward kinematics at
  home and at the fixture's two other postures lands on the recorded tips within 0.01 mm
  (scenes/robot/tests/layout.rs).

  qpos layout (nq = 18 before task objects):
    0-6   right_joint1..7      7-8  right_finger_joint1, right_finger_joint2
    9-15  left_joint1..7      16-17 left_finger_joint1,  left_finger_joint2
    18-   free joints / joints added by the task file, in file order.
  Home (PerAct2): joints [0, 10, 0, -50, 0, 70, 45] deg, fingers 0.04.
  No keyframe is defined because task files append free bodies (qpos size differs per task);
  the harness writes the home pose at reset.
-->
<mujoco model="bimanual_panda">
  <compiler angle="radian" autolimits="true"/>

  <!-- implicitfast: the large position-actuator damping (kv) and joint damping are integrated
       implicitly, which keeps the stiff Panda gains stable at dt = 2 ms.
       Elliptic cones + impratio 10 make frictional contacts stiffer in the tangential direction,
       which reduces slip of friction-only grasps (ball, tray, laptop, rope). -->
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <!-- extent/center fix the near plane (znear * extent = 1 cm, as RLBench's wrist camera) and the
       free-camera default view. -->
  <statistic extent="2" center="0.25 0 0.9"/>
  <visual>
    <global offwidth="1024" offheight="1024"/>
    <map znear="0.005" zfar="5"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.1 0.1 0.1"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.30 0.32 0.35" rgb2="0.22 0.24 0.26"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
    <material name="table" rgba="0.62 0.48 0.33 1"/>
    <material name="table_leg" rgba="0.35 0.27 0.2 1"/>
    <material name="wall" rgba="0.80 0.80 0.78 1"/>
    <material name="right_white" rgba="0.92 0.92 0.92 1"/>
    <material name="right_dark" rgba="0.25 0.25 0.28 1"/>
    <material name="left_white" rgba="0.88 0.90 0.95 1"/>
    <material name="left_dark" rgba="0.22 0.24 0.30 1"/>
    <material name="pad" rgba="0.08 0.08 0.08 1"/>
    <material name="marker" rgba="1 0 0 0.5"/>
  </asset>

  <default>
    <!-- Arm links and joints.  Joint damping + armature (reflected rotor inertia, as on the real
         Panda) damp the stiff position loops; gravcomp on the link bodies cancels gravity so the
         position actuators only have to track, not hold the arm up. -->
    <default class="panda">
      <joint type="hinge" axis="0 0 1" damping="2" armature="0.1" frictionloss="0"/>
      <site group="4"/>
      <!-- Robot geoms collide with everything of contype 1 (table, floor, task objects: MuJoCo's defaults)
           and with the other arm, never with their own arm: the left arm's geoms have contype 2 and
           conaffinity 1|4, the right arm's contype 4 and conaffinity 1|2 (set on each geom, as the arm
           sections are one template).  PerAct2's two arms are physical bodies that can meet. -->
      <geom group="2" condim="3" friction="1 0.005 0.0001"/>
      <default class="link_col">
        <geom/>
      </default>
      <default class="hand_col">
        <geom/>
      </default>
      <default class="finger">
        <!-- per-finger opening 0 (touching) .. 0.04 m; finger1 moves +y, finger2 -y (hand frame) -->
        <joint type="slide" range="0 0.04" damping="5" armature="0.05"/>
      </default>
      <default class="finger_col">
        <geom/>
      </default>
      <!-- Pads: high friction and torsional friction (condim 4) so objects are held by friction
           alone; soft-ish solref spreads the normal force over a few mm of penetration. -->
      <default class="finger_pad">
        <geom material="pad" friction="1.8 0.02 0.0001" condim="4" solref="0.01 1" solimp="0.95 0.99 0.001"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="marker">
        <site group="4" type="sphere" size="0.005" material="marker"/>
      </default>
    </default>
    <!-- Gripper: position servo on the finger tendon (mean per-finger opening, metres).
         ctrl 0 = closed, 0.04 = fully open.  kp 10000 N/m saturates at 1 cm error, so the force
         limit of 100 N on the tendon (= 50 N normal force per finger pad, 100 N summed over both
         pads) is what squeezes any object thicker than ~2 cm. -->
    <default class="gripper">
      <position kp="10000" kv="200" ctrlrange="0 0.04" forcerange="-100 100"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.4 -0.6 3.0" dir="-0.1 0.2 -1" directional="true" diffuse="0.6 0.6 0.6"
           specular="0.2 0.2 0.2" castshadow="true"/>
    <light name="fill" pos="1.5 0.8 2.2" dir="-0.6 -0.3 -0.7" directional="true" diffuse="0.25 0.25 0.25"
           specular="0 0 0" castshadow="false"/>
    <geom name="floor" type="plane" size="4 4 0.05" material="floor"/>

    <!-- Table [READ S1, README.md "Sources"]: top at z = 0.7500, footprint centre (0.30, 0), half extents
         (0.80, 0.55): x in [-0.50, 1.10], y in [-0.55, 0.55].  Both robots stand on it.  The task roots are
         2 mm higher (0.752), as in RLBench; objects rest on the top. -->
    <geom name="table" type="box" size="0.8 0.55 0.025" pos="0.3 0 0.725" material="table"/>
    <geom name="table_leg1" type="box" size="0.03 0.03 0.35" pos="-0.45 -0.50 0.35" material="table_leg"/>
    <geom name="table_leg2" type="box" size="0.03 0.03 0.35" pos="-0.45 0.50 0.35" material="table_leg"/>
    <geom name="table_leg3" type="box" size="0.03 0.03 0.35" pos="1.05 -0.50 0.35" material="table_leg"/>
    <geom name="table_leg4" type="box" size="0.03 0.03 0.35" pos="1.05 0.50 0.35" material="table_leg"/>

    <!-- The room [CHOICE]: RLBench's scene has a floor and walls behind the table, so every pixel of its views
         has depth.  Its sizes are not recorded (the .ttt is a missing blob); this room is 4.6 x 4.4 m with
         3 m walls in a light grey, large enough that no static camera sees past it (the front camera's top
         rays meet the back wall at x = -2.0 about 1.3 m up). -->
    <geom name="wall_back" type="box" size="0.05 2.2 1.5" pos="-2.05 0 1.5" material="wall"/>
    <geom name="wall_front" type="box" size="0.05 2.2 1.5" pos="2.65 0 1.5" material="wall"/>
    <geom name="wall_left" type="box" size="2.35 0.05 1.5" pos="0.3 2.25 1.5" material="wall"/>
    <geom name="wall_right" type="box" size="2.35 0.05 1.5" pos="0.3 -2.25 1.5" material="wall"/>

    <!-- Empty reference body at the nominal task root, usable as a camera targetbody. -->
    <body name="task_area_center" pos="0.25 0 0.752">
      <site name="task_area_center" class="marker" size="0.004"/>
    </body>

    <!-- Static cameras at the single-arm RLBench poses [READ S6, README.md "Sources": the camera
         extrinsics of RLBench's own single-arm test demo]; that the bimanual scene keeps them is INFERRED (the front camera likely, ~80%; the
         over-shoulder and overhead plausible, ~55%).  40 deg field of view.  MuJoCo cameras look along their
         -z with y up: xyaxes = RLBench's sensor axes times diag(-1, 1, -1).  RLBench's near/far planes
         (0.01-4.5 front, 0.01-3.2/3.3 shoulders and overhead) cannot be set per camera in MuJoCo: all cameras
         share znear 1 cm and zfar 10 m (<visual><map>), and every surface in the room is nearer than 4.5 m. -->
    <camera name="front" pos="1.35 0 1.58" xyaxes="0 1 0 -0.42262 0 0.90631" fovy="40" mode="fixed"/>
    <camera name="overhead" pos="-0.175 0 2.43" xyaxes="0 -1 0 0.90631 0 0.42262" fovy="40" mode="fixed"/>
    <camera name="over_shoulder_left" pos="-0.175 0.20 1.98" xyaxes="-0.17365 -0.98481 0 0.89254 -0.15738 0.42262" fovy="40" mode="fixed"/>
    <camera name="over_shoulder_right" pos="-0.175 -0.20 1.98" xyaxes="0.17365 -0.98481 0 0.89254 0.15738 0.42262" fovy="40" mode="fixed"/>

    <!-- ===================== RIGHT ARM (prefix "right_") ===================== -->
    <body name="right_link0" childclass="panda" pos="0.7920418 -0.2436097 0.7502148" quat="0 0 0 1">
      <site name="right_base" class="marker" size="0.01"/>
      <!-- link0 is welded to the world (static), so MuJoCo never tests it against the table. -->
      <geom class="link_col" contype="4" conaffinity="3" type="cylinder" size="0.075" fromto="0 0 0 0 0 0.14" material="right_dark"/>
      <geom class="link_col" contype="4" conaffinity="3" type="box" size="0.07 0.06 0.04" pos="-0.07 0 0.04" material="right_dark"/>
      <geom class="visual" type="cylinder" size="0.09 0.003" pos="0 0 0.003" material="right_dark"/>
      <!-- link1: 0.333 above the base, joint 1 about z -->
      <body name="right_link1" pos="0 0 0.333" gravcomp="1">
        <joint name="right_joint1" range="-2.8973 2.8973"/>
        <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.065" fromto="0 0 -0.19 0 0 -0.02" mass="4.970" material="right_white"/>
        <!-- link2: rotated -90 deg about x (joint 2 = shoulder pitch) -->
        <body name="right_link2" pos="0 0 0" quat="0.707107 -0.707107 0 0" gravcomp="1">
          <joint name="right_joint2" range="-1.7628 1.7628"/>
          <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.065" fromto="0 0 -0.06 0 0 0.06" mass="0.302" material="right_white"/>
          <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.06" fromto="0 0 0 0 -0.2 0" mass="0.348" material="right_white"/>
          <!-- link3: (0, -0.316, 0), +90 deg about x (joint 3 about the upper arm) -->
          <body name="right_link3" pos="0 -0.316 0" quat="0.707107 0.707107 0 0" gravcomp="1">
            <joint name="right_joint3" range="-2.8973 2.8973"/>
            <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.06" fromto="0 0 -0.12 0 0 0" mass="1.952" material="right_white"/>
            <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.055" fromto="0 0 0 0.0825 0 0" mass="1.278" material="right_white"/>
            <!-- link4: (0.0825, 0, 0), +90 deg about x (joint 4 = elbow) -->
            <body name="right_link4" pos="0.0825 0 0" quat="0.707107 0.707107 0 0" gravcomp="1">
              <joint name="right_joint4" range="-3.0718 -0.0698"/>
              <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.06" fromto="0 0 -0.055 0 0 0.055" mass="1.824" material="right_white"/>
              <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.055" fromto="0 0 0 -0.0825 0.12 0" mass="1.766" material="right_white"/>
              <!-- link5: PerAct2's CoppeliaSim Panda: -90 deg about x, then 4.0 deg about joint 4 (see the header) -->
              <body name="right_link5" pos="-0.1086316 0.3768960 -0.0002195" quat="0.7066758 -0.7066765 -0.0246727 0.0246734" gravcomp="1">
                <joint name="right_joint5" range="-2.8973 2.8973"/>
                <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.05" fromto="0 0 -0.26 0 0 0" mass="0.892" material="right_white"/>
                <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.04" fromto="0 0.075 -0.22 0 0.075 -0.08" mass="0.338" material="right_white"/>
                <!-- link6: +90 deg about x (joint 6 = wrist pitch) -->
                <body name="right_link6" pos="0 0 0" quat="0.707107 0.707107 0 0" gravcomp="1">
                  <joint name="right_joint6" range="-0.0175 3.7525"/>
                  <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.05" fromto="0 0 -0.04 0 0 0.03" mass="0.890" material="right_white"/>
                  <geom class="link_col" contype="4" conaffinity="3" type="capsule" size="0.045" fromto="0 0 0 0.088 0 0" mass="0.780" material="right_white"/>
                  <!-- link7: (0.088, 0, 0), +90 deg about x (joint 7 = flange roll) -->
                  <body name="right_link7" pos="0.088 0 0" quat="0.707107 0.707107 0 0" gravcomp="1">
                    <joint name="right_joint7" range="-2.8973 2.8973"/>
                    <!-- RLBench's tool frame (Panda_RightArm_tip): z = approach, y = the finger-opening axis.  The
                         actions' poses and the proprioception are this frame's. -->
                    <frame pos="0.0014083 0.0014173 0.2169351" quat="0.3826834 0 0 0.9238795">
                      <site name="right_tip" class="marker"/>
                      <!-- RLBench's attach volume (Panda_RightArm_gripper_attachProxSensor): 0.02 x 0.10 (along the
                           opening) x 0.045, from 4.6 cm behind the tip to 1 mm behind it.  "Held" means an
                           object overlaps it; the rlbench grasp mode welds what it holds when the gripper
                           closes.  Group 5: never rendered, never collides. -->
                      <geom name="right_attach" type="box" size="0.01 0.05 0.0225" pos="0 0 -0.0235" contype="0" conaffinity="0" group="5" density="0" rgba="0 0 0 0"/>
                      <!-- Wrist camera at RLBench's mount, in the tip frame (pos (-0.05, 0.002, -0.0921), looking
                           4.9 deg off the approach axis), 60 deg field of view. -->
                      <camera name="wrist_right" pos="-0.05 0.002 -0.0921" xyaxes="0 -1 0 -0.99619 0 0.08716" fovy="60"/>
                    </frame>
                    <geom class="link_col" contype="4" conaffinity="3" type="cylinder" size="0.042" fromto="0 0 -0.03 0 0 0.09" mass="0.740" material="right_white"/>
                    <!-- flange is 0.107 along link7 z; the hand is rotated -45 deg about z. -->
                    <body name="right_hand" pos="0 0 0.107" quat="0.923880 0 0 -0.382683" gravcomp="1">
                      <geom class="hand_col" contype="4" conaffinity="3" type="cylinder" size="0.04 0.005" pos="0 0 0.005" mass="0.05" material="right_dark"/>
                      <geom class="hand_col" contype="4" conaffinity="3" type="box" size="0.0315 0.1 0.026" pos="0 0 0.032" mass="0.68" material="right_dark"/>
                      <body name="right_finger1" pos="0 0 0.0584" gravcomp="1">
                        <joint name="right_finger_joint1" class="finger" axis="0 1 0"/>
                        <geom class="finger_col" contype="4" conaffinity="3" type="box" size="0.01 0.006 0.02" pos="0 0.011 0.02" mass="0.04" material="right_dark"/>
                        <geom class="finger_col" contype="4" conaffinity="3" type="box" size="0.01 0.003 0.0175" pos="0 0.008 0.0375" mass="0.02" material="right_dark"/>
                        <geom name="right_finger1_pad" class="finger_pad" contype="4" conaffinity="3" type="box" size="0.01 0.004 0.0105" pos="0 0.004 0.0445" mass="0.02"/>
                      </body>
                      <body name="right_finger2" pos="0 0 0.0584" gravcomp="1">
                        <joint name="right_finger_joint2" class="finger" axis="0 -1 0"/>
                        <geom class="finger_col" contype="4" conaffinity="3" type="box" size="0.01 0.006 0.02" pos="0 -0.011 0.02" mass="0.04" material="right_dark"/>
                        <geom class="finger_col" contype="4" conaffinity="3" type="box" size="0.01 0.003 0.0175" pos="0 -0.008 0.0375" mass="0.02" material="right_dark"/>
                        <geom name="right_finger2_pad" class="finger_pad" contype="4" conaffinity="3" type="box" size="0.01 0.004 0.0105" pos="0 -0.004 0.0445" mass="0.02"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- ===================== LEFT ARM (prefix "left_") ===================== -->
    <body name="left_link0" childclass="panda" pos="-0.2425672 0.0222053 0.7502148" quat="0.9990482 0 0 0.0436194">
      <site name="left_base" class="marker" size="0.01"/>
      <!-- link0 is welded to the world (static), so MuJoCo never tests it against the table. -->
      <geom class="link_col" contype="2" conaffinity="5" type="cylinder" size="0.075" fromto="0 0 0 0 0 0.14" material="left_dark"/>
      <geom class="link_col" contype="2" conaffinity="5" type="box" size="0.07 0.06 0.04" pos="-0.07 0 0.04" material="left_dark"/>
      <geom class="visual" type="cylinder" size="0.09 0.003" pos="0 0 0.003" material="left_dark"/>
      <!-- link1: 0.333 above the base, joint 1 about z -->
      <body name="left_link1" pos="0 0 0.333" gravcomp="1">
        <joint name="left_joint1" range="-2.8973 2.8973"/>
        <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.065" fromto="0 0 -0.19 0 0 -0.02" mass="4.970" material="left_white"/>
        <!-- link2: rotated -90 deg about x (joint 2 = shoulder pitch) -->
        <body name="left_link2" pos="0 0 0" quat="0.707107 -0.707107 0 0" gravcomp="1">
          <joint name="left_joint2" range="-1.7628 1.7628"/>
          <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.065" fromto="0 0 -0.06 0 0 0.06" mass="0.302" material="left_white"/>
          <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.06" fromto="0 0 0 0 -0.2 0" mass="0.348" material="left_white"/>
          <!-- link3: (0, -0.316, 0), +90 deg about x (joint 3 about the upper arm) -->
          <body name="left_link3" pos="0 -0.316 0" quat="0.707107 0.707107 0 0" gravcomp="1">
            <joint name="left_joint3" range="-2.8973 2.8973"/>
            <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.06" fromto="0 0 -0.12 0 0 0" mass="1.952" material="left_white"/>
            <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.055" fromto="0 0 0 0.0825 0 0" mass="1.278" material="left_white"/>
            <!-- link4: (0.0825, 0, 0), +90 deg about x (joint 4 = elbow) -->
            <body name="left_link4" pos="0.0825 0 0" quat="0.707107 0.707107 0 0" gravcomp="1">
              <joint name="left_joint4" range="-3.0718 -0.0698"/>
              <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.06" fromto="0 0 -0.055 0 0 0.055" mass="1.824" material="left_white"/>
              <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.055" fromto="0 0 0 -0.0825 0.12 0" mass="1.766" material="left_white"/>
              <!-- link5: PerAct2's CoppeliaSim Panda: -90 deg about x, then 4.0 deg about joint 4 (see the header) -->
              <body name="left_link5" pos="-0.1086316 0.3768960 -0.0002195" quat="0.7066758 -0.7066765 -0.0246727 0.0246734" gravcomp="1">
                <joint name="left_joint5" range="-2.8973 2.8973"/>
                <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.05" fromto="0 0 -0.26 0 0 0" mass="0.892" material="left_white"/>
                <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.04" fromto="0 0.075 -0.22 0 0.075 -0.08" mass="0.338" material="left_white"/>
                <!-- link6: +90 deg about x (joint 6 = wrist pitch) -->
                <body name="left_link6" pos="0 0 0" quat="0.707107 0.707107 0 0" gravcomp="1">
                  <joint name="left_joint6" range="-0.0175 3.7525"/>
                  <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.05" fromto="0 0 -0.04 0 0 0.03" mass="0.890" material="left_white"/>
                  <geom class="link_col" contype="2" conaffinity="5" type="capsule" size="0.045" fromto="0 0 0 0.088 0 0" mass="0.780" material="left_white"/>
                  <!-- link7: (0.088, 0, 0), +90 deg about x (joint 7 = flange roll) -->
                  <body name="left_link7" pos="0.088 0 0" quat="0.707107 0.707107 0 0" gravcomp="1">
                    <joint name="left_joint7" range="-2.8973 2.8973"/>
                    <!-- RLBench's tool frame (Panda_LeftArm_tip): z = approach, y = the finger-opening axis.  The
                         actions' poses and the proprioception are this frame's. -->
                    <frame pos="0.0014083 0.0014173 0.2169351" quat="0.3826834 0 0 0.9238795">
                      <site name="left_tip" class="marker"/>
                      <!-- RLBench's attach volume (Panda_LeftArm_gripper_attachProxSensor): 0.02 x 0.10 (along the
                           opening) x 0.045, from 4.6 cm behind the tip to 1 mm behind it.  "Held" means an
                           object overlaps it; the rlbench grasp mode welds what it holds when the gripper
                           closes.  Group 5: never rendered, never collides. -->
                      <geom name="left_attach" type="box" size="0.01 0.05 0.0225" pos="0 0 -0.0235" contype="0" conaffinity="0" group="5" density="0" rgba="0 0 0 0"/>
                      <!-- Wrist camera at RLBench's mount, in the tip frame (pos (-0.05, 0.002, -0.0921), looking
                           4.9 deg off the approach axis), 60 deg field of view. -->
                      <camera name="wrist_left" pos="-0.05 0.002 -0.0921" xyaxes="0 -1 0 -0.99619 0 0.08716" fovy="60"/>
                    </frame>
                    <geom class="link_col" contype="2" conaffinity="5" type="cylinder" size="0.042" fromto="0 0 -0.03 0 0 0.09" mass="0.740" material="left_white"/>
                    <!-- flange is 0.107 along link7 z; the hand is rotated -45 deg about z. -->
                    <body name="left_hand" pos="0 0 0.107" quat="0.923880 0 0 -0.382683" gravcomp="1">
                      <geom class="hand_col" contype="2" conaffinity="5" type="cylinder" size="0.04 0.005" pos="0 0 0.005" mass="0.05" material="left_dark"/>
                      <geom class="hand_col" contype="2" conaffinity="5" type="box" size="0.0315 0.1 0.026" pos="0 0 0.032" mass="0.68" material="left_dark"/>
                      <body name="left_finger1" pos="0 0 0.0584" gravcomp="1">
                        <joint name="left_finger_joint1" class="finger" axis="0 1 0"/>
                        <geom class="finger_col" contype="2" conaffinity="5" type="box" size="0.01 0.006 0.02" pos="0 0.011 0.02" mass="0.04" material="left_dark"/>
                        <geom class="finger_col" contype="2" conaffinity="5" type="box" size="0.01 0.003 0.0175" pos="0 0.008 0.0375" mass="0.02" material="left_dark"/>
                        <geom name="left_finger1_pad" class="finger_pad" contype="2" conaffinity="5" type="box" size="0.01 0.004 0.0105" pos="0 0.004 0.0445" mass="0.02"/>
                      </body>
                      <body name="left_finger2" pos="0 0 0.0584" gravcomp="1">
                        <joint name="left_finger_joint2" class="finger" axis="0 -1 0"/>
                        <geom class="finger_col" contype="2" conaffinity="5" type="box" size="0.01 0.006 0.02" pos="0 -0.011 0.02" mass="0.04" material="left_dark"/>
                        <geom class="finger_col" contype="2" conaffinity="5" type="box" size="0.01 0.003 0.0175" pos="0 -0.008 0.0375" mass="0.02" material="left_dark"/>
                        <geom name="left_finger2_pad" class="finger_pad" contype="2" conaffinity="5" type="box" size="0.01 0.004 0.0105" pos="0 -0.004 0.0445" mass="0.02"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- length = mean of the two finger openings = per-finger opening -->
    <fixed name="right_gripper_tendon">
      <joint joint="right_finger_joint1" coef="0.5"/>
      <joint joint="right_finger_joint2" coef="0.5"/>
    </fixed>
    <fixed name="left_gripper_tendon">
      <joint joint="left_finger_joint1" coef="0.5"/>
      <joint joint="left_finger_joint2" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <!-- the two fingers move symmetrically (the real gripper's mechanical coupling) -->
    <joint name="right_finger_coupling" joint1="right_finger_joint1" joint2="right_finger_joint2"
           polycoef="0 1 0 0 0" solref="0.005 1"/>
    <joint name="left_finger_coupling" joint1="left_finger_joint1" joint2="left_finger_joint2"
           polycoef="0 1 0 0 0" solref="0.005 1"/>
  </equality>

  <actuator>
    <!-- Joint position servos.  kp follows the Panda's default joint-impedance stiffness
         (4500/4500/3500/3500/2000/2000/2000); kv = kp/10 (overdamped, 0.1 s time constant).
         forcerange = the Panda's torque limits (87 Nm j1-4, 12 Nm j5-7).  ctrlrange = joint range. -->
    <position name="right_act1" joint="right_joint1" kp="4500" kv="450" ctrlrange="-2.8973 2.8973" forcerange="-87 87"/>
    <position name="right_act2" joint="right_joint2" kp="4500" kv="450" ctrlrange="-1.7628 1.7628" forcerange="-87 87"/>
    <position name="right_act3" joint="right_joint3" kp="3500" kv="350" ctrlrange="-2.8973 2.8973" forcerange="-87 87"/>
    <position name="right_act4" joint="right_joint4" kp="3500" kv="350" ctrlrange="-3.0718 -0.0698" forcerange="-87 87"/>
    <position name="right_act5" joint="right_joint5" kp="2000" kv="200" ctrlrange="-2.8973 2.8973" forcerange="-12 12"/>
    <position name="right_act6" joint="right_joint6" kp="2000" kv="200" ctrlrange="-0.0175 3.7525" forcerange="-12 12"/>
    <position name="right_act7" joint="right_joint7" kp="2000" kv="200" ctrlrange="-2.8973 2.8973" forcerange="-12 12"/>
    <position name="right_gripper" tendon="right_gripper_tendon" class="gripper"/>
    <position name="left_act1" joint="left_joint1" kp="4500" kv="450" ctrlrange="-2.8973 2.8973" forcerange="-87 87"/>
    <position name="left_act2" joint="left_joint2" kp="4500" kv="450" ctrlrange="-1.7628 1.7628" forcerange="-87 87"/>
    <position name="left_act3" joint="left_joint3" kp="3500" kv="350" ctrlrange="-2.8973 2.8973" forcerange="-87 87"/>
    <position name="left_act4" joint="left_joint4" kp="3500" kv="350" ctrlrange="-3.0718 -0.0698" forcerange="-87 87"/>
    <position name="left_act5" joint="left_joint5" kp="2000" kv="200" ctrlrange="-2.8973 2.8973" forcerange="-12 12"/>
    <position name="left_act6" joint="left_joint6" kp="2000" kv="200" ctrlrange="-0.0175 3.7525" forcerange="-12 12"/>
    <position name="left_act7" joint="left_joint7" kp="2000" kv="200" ctrlrange="-2.8973 2.8973" forcerange="-12 12"/>
    <position name="left_gripper" tendon="left_gripper_tendon" class="gripper"/>
  </actuator>
</mujoco>
