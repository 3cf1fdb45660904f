<mujoco model="phantom_premium">
  <!--
    Phantom Premium 1.5 / 1.5A haptic device (SensAble, now 3D Systems): the three actuated
    degrees of freedom (base yaw, shoulder, parallelogram-driven forearm) and a passive stylus.
    Derivation and sources of every number: models/README.md.

    Frame: origin where the base yaw axis meets the shoulder axis; z up, x forward (away from
    the base, toward the user), y to the user's left. SI units. Tip kinematics:
      x = c1 (l1 c2 + l2 s3),  y = s1 (l1 c2 + l2 s3),  z = l1 s2 - l2 c3
    with q1 = yaw, q2 = shoulder, q3 = shoulder + elbow (the absolute forearm angle, the
    tendon "forearm_angle" below).
  -->
  <compiler angle="radian" autolimits="true"/>

  <!-- The timestep is the simulator's to set (skillsim.config.SimConfig: 1/990 s, 33 physics
       steps per 1/30 s encoder sample). -->
  <option integrator="implicitfast" gravity="0 0 -9.80665">
    <flag contact="disable"/>
  </option>

  <asset>
    <material name="aluminium" rgba="0.78 0.78 0.80 1"/>
    <material name="housing" rgba="0.16 0.16 0.18 1"/>
    <material name="collision" rgba="0.2 0.6 0.9 0.3"/>
    <material name="pen" rgba="0.85 0.55 0.20 1"/>
    <material name="marker" rgba="0.9 0.2 0.2 1"/>
  </asset>

  <default>
    <default class="phantom">
      <joint type="hinge" axis="0 -1 0" damping="0.0005" frictionloss="0.01"/>
      <site group="4" size="0.004" material="marker"/>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0"
          material="aluminium"/>
        <default class="housing">
          <geom material="housing"/>
        </default>
      </default>
      <default class="collision">
        <geom type="capsule" group="3" density="0" material="collision"/>
      </default>
    </default>
  </default>

  <worldbody>
    <site name="origin" class="phantom" rgba="1 1 1 0.3"/>
    <body name="turret" childclass="phantom" gravcomp="1">
      <joint name="yaw" axis="0 0 1" range="-1.5707963 1.5707963" armature="1.9104e-4"/>
      <inertial pos="-0.010486 0.013964 -0.053808" mass="0.36159"
        diaginertia="0.0015202 0.0012112 0.0014189"/>
      <geom name="turret_column" class="housing" type="cylinder" pos="-0.02 0 -0.10"
        size="0.04 0.095"/>
      <body name="upper_arm" gravcomp="1">
        <joint name="shoulder" range="-2.1642083 2.0769418" armature="1.3548e-4"/>
        <!-- body "be" of Cavusoglu et al.: upper arm with the shoulder drive quadrant -->
        <inertial pos="-0.035189 0 0" mass="0.26784" diaginertia="1.133e-4 8.2222e-4 9.1667e-4"/>
        <geom name="upper_arm_link" class="visual" fromto="0 0 0 0.209550 0 0" size="0.006"/>
        <geom name="shoulder_quadrant" class="housing" type="cylinder" fromto="0 -0.035 0 0 -0.025 0"
          size="0.045"/>
        <geom name="upper_arm_collision" class="collision" fromto="0 0 0 0.209550 0 0" size="0.008"/>
        <body name="coupler" gravcomp="1">
          <!-- body "c": the parallelogram link parallel to the upper arm (offset l3 neglected) -->
          <inertial pos="0.104777 0 0" mass="0.026146" diaginertia="8.9e-7 1.3138e-4 1.3177e-4"/>
          <geom name="coupler_link" class="visual" fromto="0 0.012 0.0 0.17 0.012 0.0" size="0.003"/>
        </body>
        <body name="forearm" pos="0.209550 0 0" quat="0.70710678 0 0.70710678 0" gravcomp="1">
          <!-- relative angle q3 - q2: damping and friction of q3 live on the tendon -->
          <joint name="elbow" range="-1.1344640 0.9599311" damping="0" frictionloss="0"/>
          <!-- body "a": the forearm; at elbow = 0 it is perpendicular to the upper arm -->
          <inertial pos="0.0524 0 0" mass="0.02622" diaginertia="5.7e-7 6.004e-5 6.029e-5"/>
          <geom name="forearm_link" class="visual" fromto="0 0 0 0.169545 0 0" size="0.005"/>
          <geom name="forearm_collision" class="collision" fromto="0 0 0 0.169545 0 0" size="0.007"/>
          <body name="stylus" pos="0.169545 0 0" gravcomp="1">
            <!-- passive gimbal and stylus: visual only, massless in the 3-DoF model -->
            <geom name="gimbal" class="housing" type="sphere" size="0.009"/>
            <geom name="stylus_pen" class="visual" fromto="0 0 0 -0.02 0 0.11" size="0.006"
              material="pen"/>
            <site name="tip"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- q3: the absolute forearm angle. The third motor drives it from the base through the
         parallelogram, so it carries motor 3's reflected rotor inertia plus the drive link
         (body "df") as armature, and the coupled joint limit -29..214 deg. -->
    <fixed name="forearm_angle" range="-0.5061455 3.7350046" armature="8.659e-4" damping="0.0005"
      frictionloss="0.01">
      <joint joint="shoulder" coef="1"/>
      <joint joint="elbow" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- joint torques (N m); limits = 8.5 N times the largest lever arm in the workspace -->
    <motor name="motor_yaw" class="phantom" joint="yaw" ctrlrange="-3.08 3.08" forcerange="-3.08 3.08"/>
    <motor name="motor_shoulder" class="phantom" joint="shoulder" ctrlrange="-1.79 1.79"
      forcerange="-1.79 1.79"/>
    <motor name="motor_forearm" class="phantom" tendon="forearm_angle" ctrlrange="-1.45 1.45"
      forcerange="-1.45 1.45"/>
  </actuator>

  <keyframe>
    <!-- tip at the workspace centre (0.25, 0, -0.06) m: q = (0, 27.55, 22.25) deg -->
    <key name="home" qpos="0 0.48081021 -0.09240629"/>
  </keyframe>
</mujoco>
