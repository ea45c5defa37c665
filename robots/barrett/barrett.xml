<!--
  BarrettHand BH8 (DextGen's own model), built from the published kinematics in
  shared/BARRETT.md.  Primitive geoms only.  Units: metres, kilograms, radians.

  Frames
    barrett_base : the wrist flange. Origin at the flange, +z = palm normal (approach direction).
                   F3 sits on the +y side, F1 (x = -Aw) and F2 (x = +Aw) on the -y side.
    site palm    : centre of the palm surface, z = 80 mm, same axes as barrett_base
                   (in the massless child body palm_frame).
  Every finger body frame is a modified (Craig) D-H frame of Barrett's table,
      T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i),
  so each hinge turns about its body's z axis, through the body origin:
    f?_knuckle_link : frame 1 (spread axis), F1/F2 only; F3's knuckle is part of the palm
    f?_middle_link  : frame 2 (flex axis),   joint f?_prox, site f?_knuckle
    f?_distal_link  : frame 3 (distal axis), joint f?_dist, site f?_prox
    site f?_tip     : frame 4 (fingertip),   (A3, D3, 0) in frame 3, axes Rx(-pi/2)
  D-H values used: Aw = 25 mm, A1 = 50 mm, Dw = 76 mm, A2 = 70 mm, A3 = 50 mm, D3 = 9.5 mm,
  Phi2 = 0, Phi3 = 42 deg.  See README.md for the sources and the conventions.

  Couplings (equality constraints, copied with the prefix by MjSpec attach_body):
    f2_spread = f1_spread            (axes of opposite sign -> mirror-symmetric spread)
    f?_dist   = f?_prox / 3
-->
<mujoco model="barrett">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="barrett">
      <joint type="hinge" axis="0 0 1" damping="1.5" armature="0.002"/>
      <geom contype="1" conaffinity="1" condim="4" friction="1 0.005 0.0001"
            rgba="0.12 0.12 0.12 1"/>
      <site size="0.004" rgba="0.9 0.2 0.2 1" group="4"/>
      <position kp="200" forcerange="-5 5"/>
      <!-- Stiff couplings: time constant 2 x timestep (the smallest MuJoCo honours), high impedance. -->
      <equality solref="0.004 1" solimp="0.99 0.999 0.001 0.5 2"/>
      <default class="barrett_palm">
        <geom rgba="0.72 0.72 0.74 1"/>
      </default>
      <default class="barrett_spread_joint">
        <joint damping="1.2"/>
      </default>
      <default class="barrett_distal_joint">
        <joint damping="0.5" armature="0.001"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="barrett_light" pos="0 0 1" dir="0 0 -1" directional="true"/>
    <body name="barrett_base" childclass="barrett">
      <inertial pos="0 0.005 0.0367" mass="0.506" fullinertia="0.0006325 0.0004954 0.0005314 0 0 -6.744e-05"/>
      <geom name="wrist" class="barrett_palm" type="cylinder" size="0.045 0.021" pos="0 0 0.0203"/>
      <geom name="spine" class="barrett_palm" type="box" size="0.012 0.054 0.0165" pos="0 0.011 0.0577"/>
      <geom name="palm_plate" class="barrett_palm" type="box" size="0.038 0.023 0.006" pos="0 0 0.074"/>
      <geom name="f3_knuckle" type="cylinder" size="0.015 0.012" pos="0 0.05 0.076"
            euler="0 1.5707963267948966 0"/>
      <!-- The palm site sits in a massless, jointless child body only so that Pinocchio's MJCF
           parser keeps it (it drops sites of the root body); for MuJoCo it is one rigid part. -->
      <body name="palm_frame" pos="0 0 0.08">
        <site name="palm"/>
      </body>

      <!-- F1: spread axis at x = -Aw, r = -1 (hinge axis -z), j = 1 (theta offset -pi/2). -->
      <body name="f1_knuckle_link" pos="-0.025 0 0.076" xyaxes="0 -1 0 1 0 0">
        <inertial pos="0.0311256 0 0" mass="0.141" fullinertia="1.837e-05 6.849e-05 6.366e-05 0 0 0"/>
        <joint name="f1_spread" class="barrett_spread_joint" axis="0 0 -1" range="0 3.141592653589793"/>
        <geom name="f1_knuckle_box" type="box" size="0.033 0.012 0.0165" pos="0.025 0 0"/>
        <geom name="f1_knuckle_cyl" type="cylinder" size="0.015 0.012" pos="0.05 0 0"
              euler="1.5707963267948966 0 0"/>
        <body name="f1_middle_link" pos="0.05 0 0" xyaxes="1 0 0 0 0 1">
          <inertial pos="0.035 -0.00409047 0" mass="0.062" fullinertia="4.265e-06 1.492e-05 1.436e-05 0 0 0"/>
          <joint name="f1_prox" range="0 2.44346"/>
          <site name="f1_knuckle"/>
          <geom name="f1_middle_plate" type="box" size="0.035 0.003 0.0095" pos="0.035 0 0"/>
          <geom name="f1_middle_body" type="box" size="0.0155 0.0095 0.0115" pos="0.035 -0.0065 0"/>
          <body name="f1_distal_link" pos="0.07 0 0" euler="0 0 0.7330382858376184">
            <inertial pos="0.0215025 0.00408548 0" mass="0.041" fullinertia="2.975e-06 1.675e-05 1.611e-05 -2.716e-06 0 0"/>
            <joint name="f1_dist" class="barrett_distal_joint" range="0 0.8377"/>
            <site name="f1_prox"/>
            <geom name="f1_distal_base" type="cylinder" size="0.0095 0.0115"/>
            <geom name="f1_distal_web" type="box" size="0.025447249360196086 0.0065 0.0115"
                  pos="0.025 0.00475 0" euler="0 0 0.1877619465135934"/>
            <geom name="f1_distal_tip" type="cylinder" size="0.0065 0.0115" pos="0.05 0.0095 0"/>
            <site name="f1_tip" pos="0.05 0.0095 0" xyaxes="1 0 0 0 0 -1"/>
          </body>
        </body>
      </body>

      <!-- F2: spread axis at x = +Aw, r = +1 (hinge axis +z), j = 1 (theta offset -pi/2). -->
      <body name="f2_knuckle_link" pos="0.025 0 0.076" xyaxes="0 -1 0 1 0 0">
        <inertial pos="0.0311256 0 0" mass="0.141" fullinertia="1.837e-05 6.849e-05 6.366e-05 0 0 0"/>
        <joint name="f2_spread" class="barrett_spread_joint" axis="0 0 1" range="0 3.141592653589793"/>
        <geom name="f2_knuckle_box" type="box" size="0.033 0.012 0.0165" pos="0.025 0 0"/>
        <geom name="f2_knuckle_cyl" type="cylinder" size="0.015 0.012" pos="0.05 0 0"
              euler="1.5707963267948966 0 0"/>
        <body name="f2_middle_link" pos="0.05 0 0" xyaxes="1 0 0 0 0 1">
          <inertial pos="0.035 -0.00409047 0" mass="0.062" fullinertia="4.265e-06 1.492e-05 1.436e-05 0 0 0"/>
          <joint name="f2_prox" range="0 2.44346"/>
          <site name="f2_knuckle"/>
          <geom name="f2_middle_plate" type="box" size="0.035 0.003 0.0095" pos="0.035 0 0"/>
          <geom name="f2_middle_body" type="box" size="0.0155 0.0095 0.0115" pos="0.035 -0.0065 0"/>
          <body name="f2_distal_link" pos="0.07 0 0" euler="0 0 0.7330382858376184">
            <inertial pos="0.0215025 0.00408548 0" mass="0.041" fullinertia="2.975e-06 1.675e-05 1.611e-05 -2.716e-06 0 0"/>
            <joint name="f2_dist" class="barrett_distal_joint" range="0 0.8377"/>
            <site name="f2_prox"/>
            <geom name="f2_distal_base" type="cylinder" size="0.0095 0.0115"/>
            <geom name="f2_distal_web" type="box" size="0.025447249360196086 0.0065 0.0115"
                  pos="0.025 0.00475 0" euler="0 0 0.1877619465135934"/>
            <geom name="f2_distal_tip" type="cylinder" size="0.0065 0.0115" pos="0.05 0.0095 0"/>
            <site name="f2_tip" pos="0.05 0.0095 0" xyaxes="1 0 0 0 0 -1"/>
          </body>
        </body>
      </body>

      <!-- F3: r = 0, j = -1: frames 1 and 2 folded into one fixed pose,
           Rz(pi/2) Tz(Dw) Rx(pi/2) Tx(A1) = position (0, A1, Dw), axes x = +y, y = +z. -->
      <body name="f3_middle_link" pos="0 0.05 0.076" xyaxes="0 1 0 0 0 1">
        <inertial pos="0.035 -0.00409047 0" mass="0.062" fullinertia="4.265e-06 1.492e-05 1.436e-05 0 0 0"/>
        <joint name="f3_prox" range="0 2.44346"/>
        <site name="f3_knuckle"/>
        <geom name="f3_middle_plate" type="box" size="0.035 0.003 0.0095" pos="0.035 0 0"/>
        <geom name="f3_middle_body" type="box" size="0.0155 0.0095 0.0115" pos="0.035 -0.0065 0"/>
        <body name="f3_distal_link" pos="0.07 0 0" euler="0 0 0.7330382858376184">
          <inertial pos="0.0215025 0.00408548 0" mass="0.041" fullinertia="2.975e-06 1.675e-05 1.611e-05 -2.716e-06 0 0"/>
          <joint name="f3_dist" class="barrett_distal_joint" range="0 0.8377"/>
          <site name="f3_prox"/>
          <geom name="f3_distal_base" type="cylinder" size="0.0095 0.0115"/>
          <geom name="f3_distal_web" type="box" size="0.025447249360196086 0.0065 0.0115"
                pos="0.025 0.00475 0" euler="0 0 0.1877619465135934"/>
          <geom name="f3_distal_tip" type="cylinder" size="0.0065 0.0115" pos="0.05 0.0095 0"/>
          <site name="f3_tip" pos="0.05 0.0095 0" xyaxes="1 0 0 0 0 -1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- The palm is the parent of the knuckles, but MuJoCo's parent-child filter does not act
       while the palm is welded to the world (standalone use), so name these pairs explicitly. -->
  <contact>
    <exclude body1="barrett_base" body2="f1_knuckle_link"/>
    <exclude body1="barrett_base" body2="f2_knuckle_link"/>
    <exclude body1="barrett_base" body2="f3_middle_link"/>
  </contact>

  <equality>
    <joint name="spread_coupling" class="barrett" joint1="f2_spread" joint2="f1_spread" polycoef="0 1 0 0 0"/>
    <joint name="f1_distal_coupling" class="barrett" joint1="f1_dist" joint2="f1_prox" polycoef="0 0.3333333333333333 0 0 0"/>
    <joint name="f2_distal_coupling" class="barrett" joint1="f2_dist" joint2="f2_prox" polycoef="0 0.3333333333333333 0 0 0"/>
    <joint name="f3_distal_coupling" class="barrett" joint1="f3_dist" joint2="f3_prox" polycoef="0 0.3333333333333333 0 0 0"/>
  </equality>

  <actuator>
    <!-- spread moves two coupled fingers: twice the torque of a flex actuator -->
    <position name="spread" class="barrett" joint="f1_spread" ctrlrange="0 3.141592653589793"
              forcerange="-10 10"/>
    <position name="f1_prox" class="barrett" joint="f1_prox" ctrlrange="0 2.44346"/>
    <position name="f2_prox" class="barrett" joint="f2_prox" ctrlrange="0 2.44346"/>
    <position name="f3_prox" class="barrett" joint="f3_prox" ctrlrange="0 2.44346"/>
  </actuator>
</mujoco>
