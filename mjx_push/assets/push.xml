<!--
  FrankaPush physics model (authored for this project; see docs/ENV.md).

  Franka Panda kinematics from Franka's public modified-DH table
  (Craig convention, child frame = Rx(alpha) Tx(a) Rz(theta) Tz(d)):
    i  a        d      alpha
    1  0        0.333   0
    2  0        0      -pi/2
    3  0        0.316   pi/2
    4  0.0825   0       pi/2
    5 -0.0825   0.384  -pi/2
    6  0        0       pi/2
    7  0.088    0       pi/2
    F  0        0.107   0      (flange), hand rotated -45 deg about z
  so each body sits at pos = (a, -d sin(alpha), d cos(alpha)), quat = Rx(alpha).
  Joint ranges: Franka datasheet. Masses, centres of mass and inertia tensors: the
  franka_description dynamic parameters.

  Dynamics ("report", the default; docs/ENV.md): 7 joint position servos hold the neutral
  pose against a mocap weld on the ee frame (0.105 m beyond the flange), joint damping 1,
  armature 0.1, implicitfast integration. Fingers are locked (no joints): the closed
  fingers are one convex hull, from the finger bases down to the fingertips 7.4 mm below
  the ee centre. The cube has torsional and rolling friction on the floor (condim 6) and damping.
  mjx_push/push.py derives the "fast" dynamics (gravity-compensated arm, capsule finger,
  explicit Euler) and the slide / pick-and-place scenes from this file.

  Primitive geoms and one 20-vertex convex mesh (the fingers). Every geom has contype=conaffinity=0; the only collisions are
  the explicit <pair>s below.
-->
<mujoco model="franka_push">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.008" iterations="4" ls_iterations="6" solver="Newton" jacobian="dense"
          cone="pyramidal" integrator="implicitfast"/>

  <default>
    <geom contype="0" conaffinity="0" condim="3" friction="1 0.005 0.0001"/>
    <joint axis="0 0 1" armature="0.1" damping="1"/>
    <position forcerange="-87 87" ctrlrange="-3.1 3.1"/>
    <site group="3"/>
  </default>

  <asset>
    <!-- the closed fingers, hand frame, m: finger bases (z 0.0584-0.0744, 2.1 x 5.3 cm), tapering to the
         fingertips (z 0.1124, 7.4 mm below the ee centre), the pads' lower corners (z 0.1114); one convex hull -->
    <mesh name="fingers" vertex="-0.0105 -0.0263 0.0584 -0.0105 0.0263 0.0584 0.0105 -0.0263 0.0584 0.0105 0.0263 0.0584
            -0.0105 -0.0263 0.0744 -0.0105 0.0263 0.0744 0.0105 -0.0263 0.0744 0.0105 0.0263 0.0744
            -0.0091 -0.0157 0.0904 -0.0091 0.0157 0.0904 0.0091 -0.0157 0.0904 0.0091 0.0157 0.0904
            -0.0085 -0.0095 0.1114 -0.0085 0.0095 0.1114 0.0085 -0.0095 0.1114 0.0085 0.0095 0.1114
            -0.0077 -0.0143 0.1124 -0.0077 0.0143 0.1124 0.0077 -0.0143 0.1124 0.0077 0.0143 0.1124"/>
  </asset>

  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05" rgba="0.8 0.8 0.8 1"/>
    <light pos="0.5 0 2" dir="0 0 -1" directional="true"/>

    <body name="link0" pos="0 0 0">
      <inertial pos="-0.041 0 0.05" mass="2.92" diaginertia="0.0126 0.0185 0.0199"/>
      <geom name="link0_vis" type="cylinder" size="0.06 0.07" pos="0 0 0.07" rgba="0.9 0.9 0.9 1" group="1"/>
      <body name="link1" pos="0 0 0.333">
        <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684" fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
        <joint name="joint1" damping="451" range="-2.8973 2.8973"/>
        <geom name="link1_vis" type="capsule" fromto="0 0 -0.19 0 0 0" size="0.06" rgba="0.9 0.9 0.9 1" group="1"/>
        <body name="link2" quat="0.70710678 -0.70710678 0 0">
          <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926" fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
          <joint name="joint2" damping="451" range="-1.7628 1.7628"/>
          <geom name="link2_vis" type="capsule" fromto="0 0 0 0 -0.19 0" size="0.06" rgba="0.9 0.9 0.9 1" group="1"/>
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0">
            <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604" fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
            <joint name="joint3" damping="351" range="-2.8973 2.8973"/>
            <geom name="link3_vis" type="capsule" fromto="0 0 -0.12 0.0825 0 0" size="0.055" rgba="0.9 0.9 0.9 1" group="1"/>
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0">
              <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895" fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
              <joint name="joint4" damping="351" range="-3.0718 -0.0698"/>
              <geom name="link4_vis" type="capsule" fromto="0 0 0 -0.0825 0.12 0" size="0.055" rgba="0.9 0.9 0.9 1" group="1"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0">
                <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946" fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
                <joint name="joint5" damping="201" range="-2.8973 2.8973"/>
                <geom name="link5_vis" type="capsule" fromto="0 0 -0.26 0 0 0" size="0.05" rgba="0.9 0.9 0.9 1" group="1"/>
                <body name="link6" quat="0.70710678 0.70710678 0 0">
                  <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555" fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                  <joint name="joint6" damping="201" range="-0.0175 3.7525"/>
                  <geom name="link6_vis" type="capsule" fromto="0 0 0 0.088 0 0" size="0.05" rgba="0.9 0.9 0.9 1" group="1"/>
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0">
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522" fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741"/>
                    <joint name="joint7" damping="201" range="-2.8973 2.8973"/>
                    <geom name="link7_vis" type="cylinder" size="0.045 0.04" pos="0 0 0.05" rgba="0.3 0.3 0.3 1" group="1"/>
                    <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343">
                      <inertial pos="-0.01 0 0.03" mass="0.73" diaginertia="0.0010 0.0025 0.0017"/>
                      <geom name="hand_col" type="capsule" fromto="0 -0.08 0.04 0 0.08 0.04" size="0.025" rgba="0.9 0.9 0.9 1"/>
                      <geom name="fingers_col" type="mesh" mesh="fingers" rgba="0.2 0.2 0.2 1"/>
                      <body name="ee" pos="0 0 0.105">
                        <site name="ee" size="0.005" rgba="1 0 0 1"/>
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

    <body name="target" mocap="true" pos="0.64 0 0.2">
      <site name="target" size="0.005" rgba="0 1 0 1"/>
    </body>

    <body name="goal" mocap="true" pos="0.6 0.1 0.02">
      <site name="goal" type="sphere" size="0.02" rgba="1 0 0 0.4" group="1"/>
    </body>

    <body name="object" pos="0.6 0 0.02">
      <joint name="object" type="free" damping="0.01" armature="0"/>
      <geom name="object" type="box" size="0.02 0.02 0.02" mass="1" friction="1 0.005 0.0001" rgba="0.2 0.4 0.9 1"/>
    </body>
  </worldbody>

  <contact>
    <pair name="object_floor" geom1="object" geom2="floor" condim="6" friction="1 1 0.005 0.0001 0.0001"/>
    <!-- condim 3 at the fingers and the hand: sliding friction only (condim 6 there tipped more pushed
         cubes than the report env does; docs/ENV.md) -->
    <pair name="fingers_object" geom1="fingers_col" geom2="object" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="hand_object" geom1="hand_col" geom2="object" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="fingers_floor" geom1="fingers_col" geom2="floor" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
  </contact>

  <equality>
    <!-- body weld, relative pose identity: the ee frame is held at the mocap frame (docs/ENV.md: the hand
         tilts up to ~5 deg on 5 cm moves, as the report env's own model does in MuJoCo 3.17) -->
    <weld name="ee_weld" body1="target" body2="ee" relpose="0 0 0 1 0 0 0" solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2"/>
  </equality>

  <actuator>
    <!-- joint position servos holding the neutral pose (ctrl = NEUTRAL_QPOS), kp in N m / rad. Their
         velocity gain (kv = kp / 10, N m s / rad) is in the joints' damping (1 + kv): MJX's implicitfast
         keeps a force-clamped actuator's kv in the implicit step where MuJoCo C drops it, so the same
         servo would move differently under MJX; as passive damping both agree -->
    <position name="joint1" joint="joint1" kp="4500"/>
    <position name="joint2" joint="joint2" kp="4500"/>
    <position name="joint3" joint="joint3" kp="3500"/>
    <position name="joint4" joint="joint4" kp="3500"/>
    <position name="joint5" joint="joint5" kp="2000" forcerange="-12 12"/>
    <position name="joint6" joint="joint6" kp="2000" forcerange="-12 12"/>
    <position name="joint7" joint="joint7" kp="2000" forcerange="-12 12"/>
  </actuator>
</mujoco>
