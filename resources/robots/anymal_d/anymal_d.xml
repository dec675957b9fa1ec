<!--
  ANYmal D for legged_ladder, written by hand from published facts (docs: shared/docs/anymal_d.md,
  ANYbotics' public anymal_d_simple_description URDF figures). Base frame: origin at the torso centre,
  x forward, y left, z up. Legs LF, RF, LH, RH; joints HAA (about x), HFE (about y), KFE (about y).

  Kinematics (LF; hind legs mirror x, right legs mirror y):
    base -> HAA (0.304, 0.109, 0);  HAA -> HFE (0.069, 0.006, 0);  HFE -> KFE (0, 0.1805, -0.285);
    KFE -> foot centre (0.100, 0.022, -0.39246)  =>  zero-configuration foot at (0.473, 0.318, -0.6775).
  Masses: base 26.58 kg (includes the four HAA drives), per leg hip 0.366, thigh 5.13 (carries the HFE
    and KFE drives), shank + foot 0.796 kg  =>  51.748 kg in all (published total: 51.8 kg).

  ASSUMPTIONS (ours, not published):
  - Torso: a box 0.58 x 0.24 x 0.18 m (collision and inertia, uniform density):
      I = (0.1993, 0.8169, 0.8727) kg m^2.
  - Hip: a 5 cm solid sphere for inertia (3.66e-4 kg m^2); no collision geom (it sits inside the torso
    outline and the thigh capsule).
  - Thigh: inertia of a solid cylinder r = 6 cm, L = 0.34 m, centre of mass halfway to the knee:
      I = (0.0540, 0.0540, 0.00923); collision capsule r = 5 cm from below the HFE to above the KFE.
  - Shank (the foot's mass included): inertia of a rod r = 2 cm, L = 0.40 m, centre of mass halfway to
    the foot: I = (0.01069, 0.01069, 1.59e-4); collision capsule r = 2.5 cm ending 4 cm above the foot
    centre, so that a small crease stays between shank and foot (the paper's ball-foot policies use it).
  - Armature 0.01 kg m^2 per joint (reflected rotor inertia; stabilises the 400 Hz PD loop).
  - HFE and KFE ranges are the URDF's +-3 pi; the policy's soft limits are the IPO position constraint.
  - Self-collision is OFF: robot geoms have contype=1 conaffinity=0, terrain geoms contype=0
    conaffinity=1, so robot-robot and terrain-terrain pairs are never tested (MuJoCo collides a pair if
    contype_a & conaffinity_b or contype_b & conaffinity_a). This keeps the per-world contact count to
    robot-terrain contacts, which decide the speed; legs crossing the torso are left to the joint
    ranges and the policy's constraints.

  The foot is NOT part of this file: the bodies LF_FOOT ... hold only a site at the foot centre, and
  legged_ladder.robots.anymal_d.build_model(foot="ball"|...) adds the foot geoms (ball: sphere of
  radius 0.031455 m). Torques come from our controller through motor actuators (gear 1, +-80 Nm), so
  PD and an actuator network are interchangeable. Joint velocity limit of the drives: 8.5 rad/s
  (enforced as a policy constraint, not by the simulator).
-->
<mujoco model="anymal_d">
  <compiler angle="radian" autolimits="true"/>
  <!-- 400 Hz physics = the PD rate. Elliptic friction cones with impratio 10: with the default pyramidal
       cone, MuJoCo's soft friction lets the A-frame standing pose (feet 13 cm ahead of/behind the hips)
       creep outward until the robot sits down (0.62 -> 0.21 m in 5 s under kp = 80); elliptic + impratio
       10 holds it (0.576 -> 0.567 m in 5 s). -->
  <option timestep="0.0025" integrator="implicitfast" cone="elliptic" impratio="10" solver="Newton"
          iterations="10" ls_iterations="20"/>

  <default>
    <joint armature="0.01" damping="0" frictionloss="0"/>
    <!-- solref 0.005 s (= 2 timesteps, MuJoCo's stiffest stable choice) instead of 0.02 s: with the
         default, a foot sinks 1.3 cm into the ground and the stance creeps (0.576 -> 0.538 m base height
         from 0.5 s to 3 s under kp = 80); with 0.005 the foot rests on the surface and the stance holds
         (0.586 -> 0.572 m). Terrain geoms added by the builders inherit this main default. -->
    <geom contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" solref="0.005 1"/>
    <motor ctrlrange="-80 80" forcerange="-80 80" gear="1"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.62">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="26.58" diaginertia="0.1993 0.8169 0.8727"/>
      <geom name="base" type="box" size="0.29 0.12 0.09" rgba="0.85 0.45 0.1 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>

      <!-- LF -->
      <body name="LF_HIP" pos="0.304 0.109 0">
        <inertial pos="0.035 0 0" mass="0.366" diaginertia="0.000366 0.000366 0.000366"/>
        <joint name="LF_HAA" axis="1 0 0" range="-0.785 0.611"/>
        <geom class="visual" type="cylinder" size="0.05 0.04" quat="0.7071068 0 0.7071068 0"/>
        <body name="LF_THIGH" pos="0.069 0.006 0">
          <inertial pos="0 0.09 -0.1425" mass="5.13" diaginertia="0.0540 0.0540 0.00923"/>
          <joint name="LF_HFE" axis="0 1 0" range="-9.42478 9.42478"/>
          <geom name="LF_THIGH" type="capsule" size="0.05" fromto="0 0.06 -0.05 0 0.16 -0.24"/>
          <body name="LF_SHANK" pos="0 0.1805 -0.285">
            <inertial pos="0.05 0.011 -0.196" mass="0.796" diaginertia="0.01069 0.01069 0.000159"/>
            <joint name="LF_KFE" axis="0 1 0" range="-9.42478 9.42478"/>
            <geom name="LF_SHANK" type="capsule" size="0.025" fromto="0 0 0 0.0898 0.0198 -0.3525"/>
            <body name="LF_FOOT" pos="0.1 0.022 -0.39246">
              <site name="LF_foot" size="0.01"/>
            </body>
          </body>
        </body>
      </body>

      <!-- RF -->
      <body name="RF_HIP" pos="0.304 -0.109 0">
        <inertial pos="0.035 0 0" mass="0.366" diaginertia="0.000366 0.000366 0.000366"/>
        <joint name="RF_HAA" axis="1 0 0" range="-0.611 0.785"/>
        <geom class="visual" type="cylinder" size="0.05 0.04" quat="0.7071068 0 0.7071068 0"/>
        <body name="RF_THIGH" pos="0.069 -0.006 0">
          <inertial pos="0 -0.09 -0.1425" mass="5.13" diaginertia="0.0540 0.0540 0.00923"/>
          <joint name="RF_HFE" axis="0 1 0" range="-9.42478 9.42478"/>
          <geom name="RF_THIGH" type="capsule" size="0.05" fromto="0 -0.06 -0.05 0 -0.16 -0.24"/>
          <body name="RF_SHANK" pos="0 -0.1805 -0.285">
            <inertial pos="0.05 -0.011 -0.196" mass="0.796" diaginertia="0.01069 0.01069 0.000159"/>
            <joint name="RF_KFE" axis="0 1 0" range="-9.42478 9.42478"/>
            <geom name="RF_SHANK" type="capsule" size="0.025" fromto="0 0 0 0.0898 -0.0198 -0.3525"/>
            <body name="RF_FOOT" pos="0.1 -0.022 -0.39246">
              <site name="RF_foot" size="0.01"/>
            </body>
          </body>
        </body>
      </body>

      <!-- LH -->
      <body name="LH_HIP" pos="-0.304 0.109 0">
        <inertial pos="-0.035 0 0" mass="0.366" diaginertia="0.000366 0.000366 0.000366"/>
        <joint name="LH_HAA" axis="1 0 0" range="-0.785 0.611"/>
        <geom class="visual" type="cylinder" size="0.05 0.04" quat="0.7071068 0 0.7071068 0"/>
        <body name="LH_THIGH" pos="-0.069 0.006 0">
          <inertial pos="0 0.09 -0.1425" mass="5.13" diaginertia="0.0540 0.0540 0.00923"/>
          <joint name="LH_HFE" axis="0 1 0" range="-9.42478 9.42478"/>
          <geom name="LH_THIGH" type="capsule" size="0.05" fromto="0 0.06 -0.05 0 0.16 -0.24"/>
          <body name="LH_SHANK" pos="0 0.1805 -0.285">
            <inertial pos="-0.05 0.011 -0.196" mass="0.796" diaginertia="0.01069 0.01069 0.000159"/>
            <joint name="LH_KFE" axis="0 1 0" range="-9.42478 9.42478"/>
            <geom name="LH_SHANK" type="capsule" size="0.025" fromto="0 0 0 -0.0898 0.0198 -0.3525"/>
            <body name="LH_FOOT" pos="-0.1 0.022 -0.39246">
              <site name="LH_foot" size="0.01"/>
            </body>
          </body>
        </body>
      </body>

      <!-- RH -->
      <body name="RH_HIP" pos="-0.304 -0.109 0">
        <inertial pos="-0.035 0 0" mass="0.366" diaginertia="0.000366 0.000366 0.000366"/>
        <joint name="RH_HAA" axis="1 0 0" range="-0.611 0.785"/>
        <geom class="visual" type="cylinder" size="0.05 0.04" quat="0.7071068 0 0.7071068 0"/>
        <body name="RH_THIGH" pos="-0.069 -0.006 0">
          <inertial pos="0 -0.09 -0.1425" mass="5.13" diaginertia="0.0540 0.0540 0.00923"/>
          <joint name="RH_HFE" axis="0 1 0" range="-9.42478 9.42478"/>
          <geom name="RH_THIGH" type="capsule" size="0.05" fromto="0 -0.06 -0.05 0 -0.16 -0.24"/>
          <body name="RH_SHANK" pos="0 -0.1805 -0.285">
            <inertial pos="-0.05 -0.011 -0.196" mass="0.796" diaginertia="0.01069 0.01069 0.000159"/>
            <joint name="RH_KFE" axis="0 1 0" range="-9.42478 9.42478"/>
            <geom name="RH_SHANK" type="capsule" size="0.025" fromto="0 0 0 -0.0898 -0.0198 -0.3525"/>
            <body name="RH_FOOT" pos="-0.1 -0.022 -0.39246">
              <site name="RH_foot" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Torque-controlled drives: ctrl is the joint torque in Nm, written by the sim's actuator model. -->
  <actuator>
    <motor name="LF_HAA" joint="LF_HAA"/> <motor name="LF_HFE" joint="LF_HFE"/> <motor name="LF_KFE" joint="LF_KFE"/>
    <motor name="RF_HAA" joint="RF_HAA"/> <motor name="RF_HFE" joint="RF_HFE"/> <motor name="RF_KFE" joint="RF_KFE"/>
    <motor name="LH_HAA" joint="LH_HAA"/> <motor name="LH_HFE" joint="LH_HFE"/> <motor name="LH_KFE" joint="LH_KFE"/>
    <motor name="RH_HAA" joint="RH_HAA"/> <motor name="RH_HFE" joint="RH_HFE"/> <motor name="RH_KFE" joint="RH_KFE"/>
  </actuator>

  <sensor>
    <!-- IMU at the torso centre: linear acceleration (m/s^2, includes gravity as a real IMU does) and
         angular velocity (rad/s), both in the IMU (= base) frame. -->
    <accelerometer name="imu_acc" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>

    <!-- Contact sensors (contact with anything: self-collision is off, so that is the terrain).
         Feet: "found" (number of contacts, 0 = none) and the net force of the foot on the terrain in
         the world frame (N); the force ON the foot is its negative. Base, thighs and shanks: "found". -->
    <contact name="LF_foot_contact" body1="LF_FOOT" data="found force" reduce="netforce" num="1"/>
    <contact name="RF_foot_contact" body1="RF_FOOT" data="found force" reduce="netforce" num="1"/>
    <contact name="LH_foot_contact" body1="LH_FOOT" data="found force" reduce="netforce" num="1"/>
    <contact name="RH_foot_contact" body1="RH_FOOT" data="found force" reduce="netforce" num="1"/>
    <contact name="base_contact" body1="base" data="found" reduce="netforce" num="1"/>
    <contact name="LF_thigh_contact" body1="LF_THIGH" data="found" reduce="netforce" num="1"/>
    <contact name="LF_shank_contact" body1="LF_SHANK" data="found" reduce="netforce" num="1"/>
    <contact name="RF_thigh_contact" body1="RF_THIGH" data="found" reduce="netforce" num="1"/>
    <contact name="RF_shank_contact" body1="RF_SHANK" data="found" reduce="netforce" num="1"/>
    <contact name="LH_thigh_contact" body1="LH_THIGH" data="found" reduce="netforce" num="1"/>
    <contact name="LH_shank_contact" body1="LH_SHANK" data="found" reduce="netforce" num="1"/>
    <contact name="RH_thigh_contact" body1="RH_THIGH" data="found" reduce="netforce" num="1"/>
    <contact name="RH_shank_contact" body1="RH_SHANK" data="found" reduce="netforce" num="1"/>
  </sensor>
</mujoco>
