<!--
  footplace biped: a human-scale (70 kg, 1.83 m) torque-controlled biped with 6-DoF legs and flat feet.

  Segment lengths and masses: D. A. Winter, "Biomechanics and Motor Control of Human Movement",
  4th ed. (2009), Table 4.1 and Fig. 4.1, for H = 1.83 m and M = 70 kg. Longitudinal radii of
  gyration: P. de Leva (1996), J. Biomech. 29(9):1223-1230. Every number is derived, or marked as
  guessed, in README.md.

  Frames: x forward, y left, z up in the zero pose. The left leg is at +y.
  Sign conventions (right-hand rule about the parent's axis):
    hip_pitch > 0 extends the hip (thigh swings back); hip flexion is negative.
    knee > 0 flexes the knee; 0 is the straight leg.
    ankle_pitch > 0 is plantarflexion (toes down); dorsiflexion is negative.
    hip_roll > 0 and ankle_roll > 0 move the distal end towards +y.
-->
<mujoco model="biped">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="biped">
      <joint type="hinge" armature="0.03" damping="1.0"/>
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
        <motor ctrlrange="-100 100" forcerange="-100 100"/>
      </default>
      <default class="hip_roll">
        <joint axis="1 0 0" range="-0.5 0.5"/>
        <motor ctrlrange="-250 250" forcerange="-250 250"/>
      </default>
      <default class="hip_pitch">
        <joint axis="0 1 0" range="-2.0 0.5"/>
        <motor ctrlrange="-250 250" forcerange="-250 250"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="0 2.4"/>
        <motor ctrlrange="-300 300" forcerange="-300 300"/>
      </default>
      <default class="ankle_pitch">
        <joint axis="0 1 0" range="-0.9 0.9" armature="0.02" damping="0.5"/>
        <motor ctrlrange="-200 200" forcerange="-200 200"/>
      </default>
      <default class="ankle_roll">
        <joint axis="1 0 0" range="-0.4 0.4" armature="0.02" damping="0.5"/>
        <motor ctrlrange="-100 100" forcerange="-100 100"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="skin" rgba="0.78 0.66 0.58 1"/>
    <material name="cloth" rgba="0.25 0.35 0.55 1"/>
    <material name="shoe" rgba="0.15 0.15 0.15 1"/>
  </asset>

  <worldbody>
    <!-- Pelvis origin: midpoint of the hip joint centres, 0.97 m above the soles with straight legs. -->
    <body name="pelvis" pos="0 0 0.97" childclass="biped">
      <freejoint name="root"/>
      <inertial pos="0 0 0.07" mass="9.94" diaginertia="0.09576 0.04804 0.1014"/>
      <site name="pelvis" pos="0 0 0"/>
      <geom name="pelvis_visual" class="visual" type="box" size="0.09 0.15 0.08" pos="0 0 0.05"
        material="cloth"/>

      <!-- Rigid upper body: trunk, head and both arms lumped (Winter's HAT minus the pelvis). -->
      <body name="torso" pos="0 0 0.12">
        <inertial pos="0 0 0.2788" mass="37.52" diaginertia="2.781 2.346 0.8879"/>
        <site name="imu" pos="0 0 0.3"/>
        <geom name="torso_visual" class="visual" type="box" size="0.1 0.16 0.2" pos="0 0 0.2"
          material="cloth"/>
        <geom name="neck_visual" class="visual" type="capsule" fromto="0 0 0.4 0 0 0.5" size="0.05"/>
        <geom name="head_visual" class="visual" type="sphere" size="0.11" pos="0 0 0.63"/>
        <geom name="left_arm_visual" class="visual" type="capsule" fromto="0 0.225 0.38 0 0.235 -0.2"
          size="0.04"/>
        <geom name="right_arm_visual" class="visual" type="capsule"
          fromto="0 -0.225 0.38 0 -0.235 -0.2" size="0.04"/>
      </body>

      <!-- Left leg. Hip joint centre 0.09 m to the side of the pelvis origin. -->
      <body name="left_thigh" pos="0 0.09 0">
        <joint name="left_hip_yaw" class="hip_yaw"/>
        <joint name="left_hip_roll" class="hip_roll"/>
        <joint name="left_hip_pitch" class="hip_pitch"/>
        <inertial pos="0 0 -0.1941" mass="7.0" diaginertia="0.1468 0.1468 0.03124"/>
        <geom name="left_thigh_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.4484"
          size="0.065"/>
        <body name="left_shank" pos="0 0 -0.4484">
          <joint name="left_knee" class="knee"/>
          <inertial pos="0 0 -0.1949" mass="3.255" diaginertia="0.06016 0.06016 0.006863"/>
          <geom name="left_shank_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.4502"
            size="0.045"/>
          <!-- Foot origin: ankle joint centre, 0.0714 m above the sole plane. -->
          <body name="left_foot" pos="0 0 -0.4502">
            <joint name="left_ankle_pitch" class="ankle_pitch"/>
            <joint name="left_ankle_roll" class="ankle_roll"/>
            <inertial pos="0.05 0 -0.0357" mass="1.015" diaginertia="0.001277 0.005303 0.005718"/>
            <geom name="left_foot_visual" class="visual" type="box" size="0.06 0.04 0.025"
              pos="0.02 0 -0.035" material="shoe"/>
            <geom name="left_sole_visual" class="visual" type="box" size="0.12 0.05 0.01"
              pos="0.05 0 -0.0614" material="shoe"/>
            <geom name="left_sole_front_left" class="sole_contact" pos="0.17 0.05 -0.0589"/>
            <geom name="left_sole_front_right" class="sole_contact" pos="0.17 -0.05 -0.0589"/>
            <geom name="left_sole_back_left" class="sole_contact" pos="-0.07 0.05 -0.0589"/>
            <geom name="left_sole_back_right" class="sole_contact" pos="-0.07 -0.05 -0.0589"/>
            <site name="left_sole" pos="0.05 0 -0.0714"/>
          </body>
        </body>
      </body>

      <!-- Right leg: mirror image of the left leg about the x-z plane. -->
      <body name="right_thigh" pos="0 -0.09 0">
        <joint name="right_hip_yaw" class="hip_yaw"/>
        <joint name="right_hip_roll" class="hip_roll"/>
        <joint name="right_hip_pitch" class="hip_pitch"/>
        <inertial pos="0 0 -0.1941" mass="7.0" diaginertia="0.1468 0.1468 0.03124"/>
        <geom name="right_thigh_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.4484"
          size="0.065"/>
        <body name="right_shank" pos="0 0 -0.4484">
          <joint name="right_knee" class="knee"/>
          <inertial pos="0 0 -0.1949" mass="3.255" diaginertia="0.06016 0.06016 0.006863"/>
          <geom name="right_shank_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.4502"
            size="0.045"/>
          <body name="right_foot" pos="0 0 -0.4502">
            <joint name="right_ankle_pitch" class="ankle_pitch"/>
            <joint name="right_ankle_roll" class="ankle_roll"/>
            <inertial pos="0.05 0 -0.0357" mass="1.015" diaginertia="0.001277 0.005303 0.005718"/>
            <geom name="right_foot_visual" class="visual" type="box" size="0.06 0.04 0.025"
              pos="0.02 0 -0.035" material="shoe"/>
            <geom name="right_sole_visual" class="visual" type="box" size="0.12 0.05 0.01"
              pos="0.05 0 -0.0614" material="shoe"/>
            <geom name="right_sole_front_left" class="sole_contact" pos="0.17 0.05 -0.0589"/>
            <geom name="right_sole_front_right" class="sole_contact" pos="0.17 -0.05 -0.0589"/>
            <geom name="right_sole_back_left" class="sole_contact" pos="-0.07 0.05 -0.0589"/>
            <geom name="right_sole_back_right" class="sole_contact" pos="-0.07 -0.05 -0.0589"/>
            <site name="right_sole" pos="0.05 0 -0.0714"/>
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
      qpos="-0.0219138 0 0.898589 1 0 0 0
            0 0 -0.366906 0.8 -0.433094 0
            0 0 -0.366906 0.8 -0.433094 0"
      ctrl="0 0 0 -43.71 16.67 0
            0 0 0 -43.71 16.67 0"/>
  </keyframe>
</mujoco>
