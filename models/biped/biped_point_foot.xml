<!--
  footplace biped, point-foot variant: the same pelvis, torso and thighs as biped.xml, but ankle-less
  legs ending in one contact sphere each, like the robot of Zhao & Sentis (2012). 4 hinges per leg:
  hip_yaw (z), hip_roll (x), hip_pitch (y), knee (y); signs as in biped.xml. The site {side}_foot is
  the sphere centre; the ground contact point lies 0.02 m below it. Derivation: README.md.
-->
<mujoco model="biped_point_foot">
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
        <default class="point_foot">
          <geom type="sphere" size="0.02"/>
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
    </default>
  </default>

  <asset>
    <material name="skin" rgba="0.78 0.66 0.58 1"/>
    <material name="cloth" rgba="0.25 0.35 0.55 1"/>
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
          <!-- Shank and foot lumped: Winter's "leg and foot" row (0.0610 M, CoM 0.606 L, K 0.416). -->
          <inertial pos="0 0 -0.2728" mass="4.27" diaginertia="0.1498 0.1498 0.009"/>
          <geom name="left_shank_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.4916"
            size="0.045"/>
          <!-- Sphere centre 0.5216 - 0.02 m below the knee: the hip is 0.97 m high with straight legs. -->
          <geom name="left_point_foot" class="point_foot" pos="0 0 -0.4916"/>
          <site name="left_foot" pos="0 0 -0.4916"/>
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
          <!-- Shank and foot lumped: Winter's "leg and foot" row (0.0610 M, CoM 0.606 L, K 0.416). -->
          <inertial pos="0 0 -0.2728" mass="4.27" diaginertia="0.1498 0.1498 0.009"/>
          <geom name="right_shank_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.4916"
            size="0.045"/>
          <!-- Sphere centre 0.5216 - 0.02 m below the knee: the hip is 0.97 m high with straight legs. -->
          <geom name="right_point_foot" class="point_foot" pos="0 0 -0.4916"/>
          <site name="right_foot" pos="0 0 -0.4916"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="left_hip_yaw" joint="left_hip_yaw" class="hip_yaw"/>
    <motor name="left_hip_roll" joint="left_hip_roll" class="hip_roll"/>
    <motor name="left_hip_pitch" joint="left_hip_pitch" class="hip_pitch"/>
    <motor name="left_knee" joint="left_knee" class="knee"/>
    <motor name="right_hip_yaw" joint="right_hip_yaw" class="hip_yaw"/>
    <motor name="right_hip_roll" joint="right_hip_roll" class="hip_roll"/>
    <motor name="right_hip_pitch" joint="right_hip_pitch" class="hip_pitch"/>
    <motor name="right_knee" joint="right_knee" class="knee"/>
  </actuator>

  <!-- stand: both sphere feet touching z = 0 under the hips, knees flexed 0.8 rad, CoM above the
       contact points. With point feet this is an unstable equilibrium: it needs active balance.
       ctrl = static joint torques for equal vertical foot forces. -->
  <keyframe>
    <key name="stand"
      qpos="-0.0296984 0 0.885451 1 0 0 0
            0 0 -0.45373 0.8
            0 0 -0.45373 0.8"
      ctrl="0 0 0 -53.41
            0 0 0 -53.41"/>
  </keyframe>
</mujoco>
