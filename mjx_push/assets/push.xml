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
  Joint ranges: Franka datasheet. Masses / inertias: approximate franka_description
  values (diagonal part only). Fingers are locked (no joints): closed fingers are one
  capsule whose lowest point is the ee centre, 0.105 m beyond the flange.

  Primitive geoms only. Every geom has contype=conaffinity=0; the only collisions are
  the explicit <pair>s below (cube-floor, fingers-cube, hand-cube).
-->
<mujoco model="franka_push">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" iterations="4" ls_iterations="6" solver="Newton" jacobian="dense"
          cone="pyramidal" integrator="Euler">
    <flag eulerdamp="disable"/>
  </option>

  <default>
    <geom contype="0" conaffinity="0" condim="3" friction="1 0.005 0.0001"/>
    <joint axis="0 0 1" armature="0.1" damping="0"/>
    <site group="3"/>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05" rgba="0.8 0.8 0.8 1"/>
    <light pos="0.5 0 2" dir="0 0 -1" directional="true"/>

    <body name="link0" pos="0 0 0">
      <inertial pos="-0.041 0 0.05" mass="2.92" diaginertia="0.0126 0.0185 0.0199"/>
      <geom name="link0_vis" type="cylinder" size="0.06 0.07" pos="0 0 0.07" rgba="0.9 0.9 0.9 1" group="1"/>
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <inertial pos="0.0039 0.0021 -0.0476" mass="4.97" diaginertia="0.7034 0.7066 0.0091"/>
        <joint name="joint1" range="-2.8973 2.8973"/>
        <geom name="link1_vis" type="capsule" fromto="0 0 -0.19 0 0 0" size="0.06" rgba="0.9 0.9 0.9 1" group="1"/>
        <body name="link2" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
          <inertial pos="-0.0031 -0.0287 0.0035" mass="0.65" diaginertia="0.0080 0.0281 0.0260"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom name="link2_vis" type="capsule" fromto="0 0 0 0 -0.19 0" size="0.06" rgba="0.9 0.9 0.9 1" group="1"/>
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
            <inertial pos="0.0275 0.0393 -0.0665" mass="3.23" diaginertia="0.0372 0.0362 0.0108"/>
            <joint name="joint3" range="-2.8973 2.8973"/>
            <geom name="link3_vis" type="capsule" fromto="0 0 -0.12 0.0825 0 0" size="0.055" rgba="0.9 0.9 0.9 1" group="1"/>
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
              <inertial pos="-0.0532 0.1044 0.0275" mass="3.59" diaginertia="0.0259 0.0196 0.0283"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom name="link4_vis" type="capsule" fromto="0 0 0 -0.0825 0.12 0" size="0.055" rgba="0.9 0.9 0.9 1" group="1"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
                <inertial pos="-0.0120 0.0411 -0.0384" mass="1.23" diaginertia="0.0355 0.0295 0.0086"/>
                <joint name="joint5" range="-2.8973 2.8973"/>
                <geom name="link5_vis" type="capsule" fromto="0 0 -0.26 0 0 0" size="0.05" rgba="0.9 0.9 0.9 1" group="1"/>
                <body name="link6" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                  <inertial pos="0.0601 -0.0141 -0.0105" mass="1.67" diaginertia="0.0020 0.0044 0.0054"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom name="link6_vis" type="capsule" fromto="0 0 0 0.088 0 0" size="0.05" rgba="0.9 0.9 0.9 1" group="1"/>
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                    <inertial pos="0.0105 -0.0043 0.0616" mass="0.74" diaginertia="0.0125 0.0100 0.0048"/>
                    <joint name="joint7" range="-2.8973 2.8973"/>
                    <geom name="link7_vis" type="cylinder" size="0.045 0.04" pos="0 0 0.05" rgba="0.3 0.3 0.3 1" group="1"/>
                    <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343" gravcomp="1">
                      <inertial pos="-0.01 0 0.03" mass="0.73" diaginertia="0.0010 0.0025 0.0017"/>
                      <geom name="hand_col" type="capsule" fromto="0 -0.08 0.04 0 0.08 0.04" size="0.025" rgba="0.9 0.9 0.9 1"/>
                      <geom name="fingers_col" type="capsule" fromto="0 0 0.065 0 0 0.095" size="0.01" rgba="0.2 0.2 0.2 1"/>
                      <site name="ee" pos="0 0 0.105" size="0.005" rgba="1 0 0 1"/>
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
      <freejoint name="object"/>
      <geom name="object" type="box" size="0.02 0.02 0.02" mass="1" friction="1 0.005 0.0001" rgba="0.2 0.4 0.9 1"/>
    </body>
  </worldbody>

  <contact>
    <pair name="object_floor" geom1="object" geom2="floor" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="fingers_object" geom1="fingers_col" geom2="object" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair name="hand_object" geom1="hand_col" geom2="object" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
  </contact>

  <equality>
    <weld name="ee_weld" site1="target" site2="ee" solref="0.02 0.6" solimp="0.99 0.999 0.001 0.5 2"/>
  </equality>
</mujoco>
