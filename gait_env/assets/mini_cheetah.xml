<!--
  MIT Mini Cheetah, written from Cheetah-Software common/include/Dynamics/MiniCheetah.h
  (see README.md in this folder for the source of every number and the choices made).

  Frames: x forward, y left, z up. Leg order FR, FL, HR, HL (gait_env.legs), so that
  qpos[7:19], qvel[6:18] and ctrl[0:12] reshape to (4, 3) = (leg, [abad, hip, knee]).
  Joint signs: all hip/knee axes are +y, so a positive hip angle swings the knee backwards
  and the knee angle is negative when bent (knees point backwards on all four legs).
  Collision: only the feet and the trunk box collide, and only with the world
  (robot geoms contype 0 / conaffinity 1, floor contype 1 / conaffinity 0).
-->
<mujoco model="mini_cheetah">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="100"/>

  <default>
    <joint type="hinge" damping="0.01" frictionloss="0.2"/>
    <motor gear="1" ctrllimited="true"/>
    <geom contype="0" conaffinity="0"/>
    <default class="abad">
      <!-- armature = rotor inertia 63e-6 kg m^2 * gear 6^2 -->
      <joint axis="1 0 0" range="-0.8 0.8" armature="0.002268"/>
      <motor ctrlrange="-18 18"/>
    </default>
    <default class="hip">
      <joint axis="0 1 0" range="-2.6 2.6" armature="0.002268"/>
      <motor ctrlrange="-18 18"/>
    </default>
    <default class="knee">
      <!-- armature = 63e-6 * 9.33^2; one-sided range: the knee only bends backwards -->
      <joint axis="0 1 0" range="-2.7 -0.3" armature="0.005484"/>
      <motor ctrlrange="-28 28"/>
    </default>
    <default class="visual">
      <geom group="1" rgba="0.25 0.25 0.3 1"/>
    </default>
    <default class="foot">
      <geom type="sphere" size="0.019" friction="0.8 0.005 0.0001" condim="3" solref="0.005 1"
            conaffinity="1" group="2" rgba="0.1 0.1 0.1 1"/>
    </default>
  </default>

  <worldbody>
    <body name="trunk" pos="0 0 0.29">
      <freejoint name="root"/>
      <!-- 3.3 kg body + 4 ab/ad rotors (0.055 kg each) -->
      <inertial pos="0 0 0" mass="3.52" diaginertia="0.011253 0.036203 0.042673"/>
      <geom name="trunk_geom" type="box" size="0.19 0.049 0.05" conaffinity="1"
            rgba="0.75 0.75 0.8 1"/>
      <body name="FR_abad" pos="0.19 -0.049 0">
        <inertial pos="0 -0.036 0" mass="0.595" diaginertia="381e-6 560e-6 444e-6"/>
        <joint name="FR_abad_joint" class="abad"/>
        <geom class="visual" type="cylinder" size="0.045 0.02" pos="0 -0.03 0" zaxis="0 1 0"/>
        <body name="FR_thigh" pos="0 -0.062 0">
          <inertial pos="0 -0.016 -0.02" mass="0.689" diaginertia="1983e-6 2103e-6 408e-6"/>
          <joint name="FR_hip_joint" class="hip"/>
          <geom class="visual" type="capsule" size="0.02" fromto="0 0 0 0 0 -0.209"/>
          <body name="FR_shank" pos="0 0 -0.209">
            <inertial pos="0 0 -0.061" mass="0.064" diaginertia="248e-6 245e-6 6e-6"/>
            <joint name="FR_knee_joint" class="knee"/>
            <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0 0 -0.195"/>
            <site name="FR_foot" pos="0 0 -0.195" size="0.005"/>
            <geom name="FR_foot_geom" class="foot" pos="0 0 -0.195"/>
          </body>
        </body>
      </body>
      <body name="FL_abad" pos="0.19 0.049 0">
        <inertial pos="0 0.036 0" mass="0.595" diaginertia="381e-6 560e-6 444e-6"/>
        <joint name="FL_abad_joint" class="abad"/>
        <geom class="visual" type="cylinder" size="0.045 0.02" pos="0 0.03 0" zaxis="0 1 0"/>
        <body name="FL_thigh" pos="0 0.062 0">
          <inertial pos="0 0.016 -0.02" mass="0.689" diaginertia="1983e-6 2103e-6 408e-6"/>
          <joint name="FL_hip_joint" class="hip"/>
          <geom class="visual" type="capsule" size="0.02" fromto="0 0 0 0 0 -0.209"/>
          <body name="FL_shank" pos="0 0 -0.209">
            <inertial pos="0 0 -0.061" mass="0.064" diaginertia="248e-6 245e-6 6e-6"/>
            <joint name="FL_knee_joint" class="knee"/>
            <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0 0 -0.195"/>
            <site name="FL_foot" pos="0 0 -0.195" size="0.005"/>
            <geom name="FL_foot_geom" class="foot" pos="0 0 -0.195"/>
          </body>
        </body>
      </body>
      <body name="HR_abad" pos="-0.19 -0.049 0">
        <inertial pos="0 -0.036 0" mass="0.595" diaginertia="381e-6 560e-6 444e-6"/>
        <joint name="HR_abad_joint" class="abad"/>
        <geom class="visual" type="cylinder" size="0.045 0.02" pos="0 -0.03 0" zaxis="0 1 0"/>
        <body name="HR_thigh" pos="0 -0.062 0">
          <inertial pos="0 -0.016 -0.02" mass="0.689" diaginertia="1983e-6 2103e-6 408e-6"/>
          <joint name="HR_hip_joint" class="hip"/>
          <geom class="visual" type="capsule" size="0.02" fromto="0 0 0 0 0 -0.209"/>
          <body name="HR_shank" pos="0 0 -0.209">
            <inertial pos="0 0 -0.061" mass="0.064" diaginertia="248e-6 245e-6 6e-6"/>
            <joint name="HR_knee_joint" class="knee"/>
            <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0 0 -0.195"/>
            <site name="HR_foot" pos="0 0 -0.195" size="0.005"/>
            <geom name="HR_foot_geom" class="foot" pos="0 0 -0.195"/>
          </body>
        </body>
      </body>
      <body name="HL_abad" pos="-0.19 0.049 0">
        <inertial pos="0 0.036 0" mass="0.595" diaginertia="381e-6 560e-6 444e-6"/>
        <joint name="HL_abad_joint" class="abad"/>
        <geom class="visual" type="cylinder" size="0.045 0.02" pos="0 0.03 0" zaxis="0 1 0"/>
        <body name="HL_thigh" pos="0 0.062 0">
          <inertial pos="0 0.016 -0.02" mass="0.689" diaginertia="1983e-6 2103e-6 408e-6"/>
          <joint name="HL_hip_joint" class="hip"/>
          <geom class="visual" type="capsule" size="0.02" fromto="0 0 0 0 0 -0.209"/>
          <body name="HL_shank" pos="0 0 -0.209">
            <inertial pos="0 0 -0.061" mass="0.064" diaginertia="248e-6 245e-6 6e-6"/>
            <joint name="HL_knee_joint" class="knee"/>
            <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0 0 -0.195"/>
            <site name="HL_foot" pos="0 0 -0.195" size="0.005"/>
            <geom name="HL_foot_geom" class="foot" pos="0 0 -0.195"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="FR_abad" class="abad" joint="FR_abad_joint"/>
    <motor name="FR_hip" class="hip" joint="FR_hip_joint"/>
    <motor name="FR_knee" class="knee" joint="FR_knee_joint"/>
    <motor name="FL_abad" class="abad" joint="FL_abad_joint"/>
    <motor name="FL_hip" class="hip" joint="FL_hip_joint"/>
    <motor name="FL_knee" class="knee" joint="FL_knee_joint"/>
    <motor name="HR_abad" class="abad" joint="HR_abad_joint"/>
    <motor name="HR_hip" class="hip" joint="HR_hip_joint"/>
    <motor name="HR_knee" class="knee" joint="HR_knee_joint"/>
    <motor name="HL_abad" class="abad" joint="HL_abad_joint"/>
    <motor name="HL_hip" class="hip" joint="HL_hip_joint"/>
    <motor name="HL_knee" class="knee" joint="HL_knee_joint"/>
  </actuator>
</mujoco>
