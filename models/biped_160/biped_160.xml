<!--
  footplace biped_160: the footplace biped's derivation at H = 1.60 m and M = 55 kg: a torque-controlled
  biped with 6-DoF legs and flat feet.

  Segment lengths and masses: D. A. Winter, "Biomechanics and Motor Control of Human Movement",
  4th ed. (2009), Table 4.1 and Fig. 4.1, for H = 1.60 m and M = 55 kg. Longitudinal radii of
  gyration: P. de Leva (1996), J. Biomech. 29(9):1223-1230. Every number is derived, or marked as
  guessed, in README.md; models/anthropometry.py computes them and tests/test_model.py holds this
  file to it.

  Frames: x forward, y left, z up in the zero pose. The left leg is at +y.
  Sign conventions (right-hand rule about the parent's axis):
    hip_pitch > 0 extends the hip (thigh swings back); hip flexion is negative.
    knee > 0 flexes the knee; 0 is the straight leg.
    ankle_pitch > 0 is plantarflexion (toes down); dorsiflexion is negative.
    hip_roll > 0 and ankle_roll > 0 move the distal end towards +y.
-->
<mujoco model="biped_160">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="biped">
      <joint type="hinge" armature="0.018" damping="0.6"/>
      <motor gear="1"/>
      <site group="5" size="0.01" rgba="1 0.3 0.3 1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" material="skin"/>
      </default>
      <default class="collision">
        <geom group="3" condim="3" friction="1.0 0.02 0.001" solref="0.002 1" rgba="0.9 0.4 0.1 1"/>
        <default class="sole_contact">
          <geom type="sphere" size="0.0125"/>
        </default>
      </default>
      <default class="hip_yaw">
        <joint axis="0 0 1" range="-0.7 0.7"/>
        <motor ctrlrange="-80 80" forcerange="-80 80"/>
      </default>
      <default class="hip_roll">
        <joint axis="1 0 0" range="-0.5 0.5"/>
        <motor ctrlrange="-195 195" forcerange="-195 195"/>
      </default>
      <default class="hip_pitch">
        <joint axis="0 1 0" range="-2.0 0.5"/>
        <motor ctrlrange="-195 195" forcerange="-195 195"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="0 2.4"/>
        <motor ctrlrange="-235 235" forcerange="-235 235"/>
      </default>
      <default class="ankle_pitch">
        <joint axis="0 1 0" range="-0.9 0.9" armature="0.012" damping="0.3"/>
        <motor ctrlrange="-155 155" forcerange="-155 155"/>
      </default>
      <default class="ankle_roll">
        <joint axis="1 0 0" range="-0.4 0.4" armature="0.012" damping="0.3"/>
        <motor ctrlrange="-80 80" forcerange="-80 80"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="skin" rgba="0.78 0.66 0.58 1"/>
    <material name="cloth" rgba="0.25 0.35 0.55 1"/>
    <material name="shoe" rgba="0.15 0.15 0.15 1"/>
  </asset>

  <worldbody>
    <!-- Pelvis origin: midpoint of the hip joint centres, 0.848 m above the soles with straight legs. -->
    <body name="pelvis" pos="0 0 0.848" childclass="biped">
      <freejoint name="root"/>
      <inertial pos="0 0 0.0612" mass="7.81" diaginertia="0.05751 0.02886 0.0609"/>
      <site name="pelvis" pos="0 0 0"/>
      <geom name="pelvis_visual" class="visual" type="box" size="0.0787 0.1311 0.0699" pos="0 0 0.0437"
        material="cloth"/>

      <!-- Rigid upper body: trunk, head and both arms lumped (Winter's HAT minus the pelvis). -->
      <body name="torso" pos="0 0 0.1049">
        <inertial pos="0 0 0.2437" mass="29.48" diaginertia="1.67 1.409 0.5333"/>
        <site name="imu" pos="0 0 0.2623"/>
        <geom name="torso_visual" class="visual" type="box" size="0.0874 0.1399 0.1749" pos="0 0 0.1749"
          material="cloth"/>
        <geom name="neck_visual" class="visual" type="capsule" fromto="0 0 0.3497 0 0 0.4372" size="0.0437"/>
        <geom name="head_visual" class="visual" type="sphere" size="0.0962" pos="0 0 0.5508"/>
        <geom name="left_arm_visual" class="visual" type="capsule" fromto="0 0.1967 0.3322 0 0.2055 -0.1749"
          size="0.035"/>
        <geom name="right_arm_visual" class="visual" type="capsule"
          fromto="0 -0.1967 0.3322 0 -0.2055 -0.1749" size="0.035"/>
      </body>

      <!-- Left leg. Hip joint centre 0.0787 m to the side of the pelvis origin. -->
      <body name="left_thigh" pos="0 0.0787 0">
        <joint name="left_hip_yaw" class="hip_yaw"/>
        <joint name="left_hip_roll" class="hip_roll"/>
        <joint name="left_hip_pitch" class="hip_pitch"/>
        <inertial pos="0 0 -0.1697" mass="5.5" diaginertia="0.08817 0.08817 0.01876"/>
        <geom name="left_thigh_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.392"
          size="0.0568"/>
        <body name="left_shank" pos="0 0 -0.392">
          <joint name="left_knee" class="knee"/>
          <inertial pos="0 0 -0.1704" mass="2.5575" diaginertia="0.03614 0.03614 0.004122"/>
          <geom name="left_shank_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.3936"
            size="0.0393"/>
          <!-- Foot origin: ankle joint centre, 0.0624 m above the sole plane. -->
          <body name="left_foot" pos="0 0 -0.3936">
            <joint name="left_ankle_pitch" class="ankle_pitch"/>
            <joint name="left_ankle_roll" class="ankle_roll"/>
            <inertial pos="0.0437 0 -0.0312" mass="0.7975" diaginertia="0.0007668 0.003185 0.003434"/>
            <geom name="left_foot_visual" class="visual" type="box" size="0.0525 0.035 0.0219"
              pos="0.0175 0 -0.0306" material="shoe"/>
            <geom name="left_sole_visual" class="visual" type="box" size="0.1049 0.0437 0.01"
              pos="0.0437 0 -0.0524" material="shoe"/>
            <geom name="left_sole_front_left" class="sole_contact" pos="0.1486 0.0437 -0.0499"/>
            <geom name="left_sole_front_right" class="sole_contact" pos="0.1486 -0.0437 -0.0499"/>
            <geom name="left_sole_back_left" class="sole_contact" pos="-0.0612 0.0437 -0.0499"/>
            <geom name="left_sole_back_right" class="sole_contact" pos="-0.0612 -0.0437 -0.0499"/>
            <site name="left_sole" pos="0.0437 0 -0.0624"/>
          </body>
        </body>
      </body>

      <!-- Right leg: mirror image of the left leg about the x-z plane. Hip joint centre 0.0787 m to the side of the pelvis origin. -->
      <body name="right_thigh" pos="0 -0.0787 0">
        <joint name="right_hip_yaw" class="hip_yaw"/>
        <joint name="right_hip_roll" class="hip_roll"/>
        <joint name="right_hip_pitch" class="hip_pitch"/>
        <inertial pos="0 0 -0.1697" mass="5.5" diaginertia="0.08817 0.08817 0.01876"/>
        <geom name="right_thigh_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.392"
          size="0.0568"/>
        <body name="right_shank" pos="0 0 -0.392">
          <joint name="right_knee" class="knee"/>
          <inertial pos="0 0 -0.1704" mass="2.5575" diaginertia="0.03614 0.03614 0.004122"/>
          <geom name="right_shank_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.3936"
            size="0.0393"/>
          <!-- Foot origin: ankle joint centre, 0.0624 m above the sole plane. -->
          <body name="right_foot" pos="0 0 -0.3936">
            <joint name="right_ankle_pitch" class="ankle_pitch"/>
            <joint name="right_ankle_roll" class="ankle_roll"/>
            <inertial pos="0.0437 0 -0.0312" mass="0.7975" diaginertia="0.0007668 0.003185 0.003434"/>
            <geom name="right_foot_visual" class="visual" type="box" size="0.0525 0.035 0.0219"
              pos="0.0175 0 -0.0306" material="shoe"/>
            <geom name="right_sole_visual" class="visual" type="box" size="0.1049 0.0437 0.01"
              pos="0.0437 0 -0.0524" material="shoe"/>
            <geom name="right_sole_front_left" class="sole_contact" pos="0.1486 0.0437 -0.0499"/>
            <geom name="right_sole_front_right" class="sole_contact" pos="0.1486 -0.0437 -0.0499"/>
            <geom name="right_sole_back_left" class="sole_contact" pos="-0.0612 0.0437 -0.0499"/>
            <geom name="right_sole_back_right" class="sole_contact" pos="-0.0612 -0.0437 -0.0499"/>
            <site name="right_sole" pos="0.0437 0 -0.0624"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="left_hip_yaw" joint="left_hip_yaw" class="hip_yaw"/>
    <motor name="left_hip_roll" joint="left_hip_roll" class="hip_roll"/>
    <motor name="left_hip_pitch" joint="left_hip_pitch" class="hip_pitch"/>
    <motor name="left_knee" joint="left_knee" class="knee"/>
    <motor name="left_ankle_pitch" joint="left_ankle_pitch" class="ankle_pitch"/>
    <motor name="left_ankle_roll" joint="left_ankle_roll" class="ankle_roll"/>
    <motor name="right_hip_yaw" joint="right_hip_yaw" class="hip_yaw"/>
    <motor name="right_hip_roll" joint="right_hip_roll" class="hip_roll"/>
    <motor name="right_hip_pitch" joint="right_hip_pitch" class="hip_pitch"/>
    <motor name="right_knee" joint="right_knee" class="knee"/>
    <motor name="right_ankle_pitch" joint="right_ankle_pitch" class="ankle_pitch"/>
    <motor name="right_ankle_roll" joint="right_ankle_roll" class="ankle_roll"/>
  </actuator>

  <!-- stand: soles flat on z = 0 under the hips, knees flexed 0.8 rad, CoM above the sole centres.
       ctrl = static joint torques for equal vertical sole forces (see README). -->
  <keyframe>
    <key name="stand"
      qpos="-0.0191608 0 0.78557 1 0 0 0
            0 0 -0.366941 0.8 -0.433059 0
            0 0 -0.366941 0.8 -0.433059 0"
      ctrl="0 0 0 -30.03 11.45 0
            0 0 0 -30.03 11.45 0"/>
  </keyframe>
</mujoco>
