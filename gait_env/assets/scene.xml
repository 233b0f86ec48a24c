<!--
  Mini Cheetah on a flat floor. The `home` keyframe stands at the nominal trunk height
  0.29 m with the feet directly under the hips: hip 0.7947483 rad, knee -1.6656755 rad on
  every leg, from the law of cosines with thigh 0.209 m, shank 0.195 m and hip-to-foot-centre
  distance 0.272 m. The foot sphere centres sit at z = 0.018 m, 1 mm below the foot radius
  0.019 m: the static penetration of the default soft contact under the robot's weight, so
  the feet are in contact from the first step and the stand starts at equilibrium.
-->
<mujoco model="mini_cheetah_scene">
  <include file="mini_cheetah.xml"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-20"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0"
             width="512" height="3072"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             width="512" height="512" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" friction="0.8 0.005 0.0001"
          contype="1" conaffinity="0"/>
    <!-- A world camera in trackcom mode follows the centre of mass of the whole model,
         i.e. of the robot, keeping its offset from it and its orientation fixed. -->
    <camera name="track" mode="trackcom" pos="0.4 -1.1 0.5" xyaxes="0.94 0.34 0 -0.1 0.28 0.95"/>
  </worldbody>

  <keyframe>
    <key name="home" qpos="0 0 0.29 1 0 0 0  0 0.7947483 -1.6656755  0 0.7947483 -1.6656755  0 0.7947483 -1.6656755  0 0.7947483 -1.6656755" ctrl="0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
