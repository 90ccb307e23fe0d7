<mujoco model="biped scene">
  <include file="biped.xml"/>

  <statistic center="0 0 0.9" extent="1.8"/>

  <visual>
    <global offwidth="1280" offheight="960" azimuth="150" elevation="-15"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
  </visual>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0"
      width="32" height="32"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      mark="edge" markrgb="0.8 0.8 0.8" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <!-- priority="1": the floor's contact parameters govern its contacts with the feet (no solref
         averaging). They equal the biped's collision class, so results match either way. -->
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" priority="1" condim="3"
      friction="1.0 0.02 0.001" solref="0.002 1"/>
  </worldbody>
</mujoco>
