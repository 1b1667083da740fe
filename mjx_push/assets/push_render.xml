<!--
  FrankaPush render model (visuals only; see docs/VIDEOS.md).

  The same bodies, joints, body poses and inertials as push.xml in the same order, so a
  physics qpos (7 arm joints + the cube's free joint, nq = 14, nv = 13) and the two mocap
  bodies (target, goal) map 1:1 onto this model; tests/test_render.py checks it. Everything
  here is for looks: Panda-like primitive geoms (white links, grey joint housings, dark
  flange and fingers), a table with a builtin checker texture on a ground plane, lights,
  a red cube, and the goal as a semi-transparent green sphere of radius 0.05 m (the default
  success threshold) with a disc of the same radius on the table.

  No contact pairs, no equality: this model is never stepped, only mj_forward'ed from a
  physics state. Every geom has contype = conaffinity = 0. Primitives and builtin textures
  only (nothing is loaded from disk).
-->
<mujoco model="franka_push_render">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" integrator="Euler"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="150" elevation="-25"/>
    <quality shadowsize="2048" offsamples="4"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.25 0.25 0.25" specular="0.05 0.05 0.05"/>
    <map znear="0.01" zfar="20" haze="0.2"/>
    <rgba haze="0.86 0.9 0.95 1"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.86 0.9 0.95" rgb2="0.55 0.62 0.72"
             width="256" height="256"/>
    <texture name="checker" type="2d" builtin="checker" rgb1="0.86 0.86 0.83" rgb2="0.7 0.72 0.75"
             width="256" height="256" mark="edge" markrgb="0.6 0.62 0.65"/>
    <texture name="ground" type="2d" builtin="flat" rgb1="0.42 0.4 0.38" rgb2="0.36 0.34 0.32"
             width="128" height="128" />
    <material name="tabletop" texture="checker" texrepeat="14 12" reflectance="0" specular="0.05"/>
    <material name="ground" texture="ground" texrepeat="8 8" reflectance="0"/>
    <material name="wood" rgba="0.55 0.4 0.27 1" specular="0.1"/>
    <material name="white" rgba="0.95 0.95 0.95 1" specular="0.4" shininess="0.5"/>
    <material name="grey" rgba="0.72 0.74 0.77 1" specular="0.4" shininess="0.5"/>
    <material name="dark" rgba="0.18 0.18 0.2 1" specular="0.3" shininess="0.3"/>
    <material name="cube" rgba="0.85 0.1 0.1 1" specular="0.3" shininess="0.3"/>
    <material name="goal" rgba="0.1 0.85 0.2 0.35" specular="0"/>
    <material name="goal_disc" rgba="0.1 0.75 0.2 0.55" specular="0"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <joint axis="0 0 1" armature="0.1" damping="0"/>
    <site group="3"/>
    <default class="housing">
      <geom type="cylinder" material="grey"/>
    </default>
    <default class="link">
      <geom type="capsule" material="white"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="1.2 -1.0 2.2" dir="-0.45 0.4 -0.8" directional="true" castshadow="true"
           diffuse="0.5 0.5 0.5" specular="0.15 0.15 0.15"/>
    <light name="fill" pos="-0.6 1.0 1.8" dir="0.4 -0.4 -0.8" directional="true" castshadow="false"
           diffuse="0.25 0.25 0.27" specular="0 0 0"/>

    <!-- table: the physics floor plane (z = 0) drawn as a finite checkered top -->
    <geom name="floor" type="plane" size="0.7 0.6 0.05" pos="0.35 0 0" material="tabletop"/>
    <geom name="table_slab" type="box" size="0.7 0.6 0.02" pos="0.35 0 -0.0205" material="wood"/>
    <geom name="leg1" type="box" size="0.03 0.03 0.36" pos="-0.3 -0.53 -0.4" material="wood"/>
    <geom name="leg2" type="box" size="0.03 0.03 0.36" pos="-0.3 0.53 -0.4" material="wood"/>
    <geom name="leg3" type="box" size="0.03 0.03 0.36" pos="1.0 -0.53 -0.4" material="wood"/>
    <geom name="leg4" type="box" size="0.03 0.03 0.36" pos="1.0 0.53 -0.4" material="wood"/>
    <geom name="ground" type="plane" size="4 4 0.1" pos="0 0 -0.76" material="ground"/>

    <camera name="front" pos="1.35 -0.85 0.85" xyaxes="0.6866 0.7270 0 -0.3171 0.2995 0.8999" fovy="45"/>
    <camera name="side" pos="0.5 -1.45 0.7" xyaxes="0.9994 0.0345 0 -0.0102 0.2961 0.9551" fovy="45"/>
    <camera name="workspace" pos="1.2 -0.62 0.62" xyaxes="0.7071 0.7071 0 -0.3607 0.3607 0.8601" fovy="40"/>
    <camera name="top" pos="1.05 0 1.25" xyaxes="0.0000 1.0000 0 -0.9409 0.0000 0.3387" fovy="45"/>

    <body name="link0" pos="0 0 0">
      <inertial pos="-0.041 0 0.05" mass="2.92" diaginertia="0.0126 0.0185 0.0199"/>
      <geom name="base_plate" type="box" size="0.11 0.09 0.008" pos="-0.04 0 0.008" material="dark"/>
      <geom name="link0_vis" type="cylinder" size="0.065 0.07" pos="0 0 0.078" material="white"/>
      <geom name="link0_back" type="box" size="0.05 0.055 0.06" pos="-0.075 0 0.07" material="white"/>
      <geom name="link0_ring" type="cylinder" size="0.067 0.006" pos="0 0 0.148" material="dark"/>
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <inertial pos="0.0039 0.0021 -0.0476" mass="4.97" diaginertia="0.7034 0.7066 0.0091"/>
        <joint name="joint1" range="-2.8973 2.8973"/>
        <geom name="link1_vis" class="link" fromto="0 0 -0.18 0 0 -0.04" size="0.06"/>
        <geom name="link1_shoulder" class="link" fromto="0 -0.06 0 0 0.06 0" size="0.06"/>
        <body name="link2" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
          <inertial pos="-0.0031 -0.0287 0.0035" mass="0.65" diaginertia="0.0080 0.0281 0.0260"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom name="link2_housing" class="housing" size="0.062 0.065"/>
          <geom name="link2_vis" class="link" fromto="0 -0.05 0 0 -0.2 0" size="0.058"/>
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
            <inertial pos="0.0275 0.0393 -0.0665" mass="3.23" diaginertia="0.0372 0.0362 0.0108"/>
            <joint name="joint3" range="-2.8973 2.8973"/>
            <geom name="link3_vis" class="link" fromto="0 0 -0.12 0 0 -0.02" size="0.056"/>
            <geom name="link3_elbow" class="link" fromto="0 0 0 0.0825 0 0" size="0.056"/>
            <geom name="link3_ring" type="cylinder" size="0.058 0.005" pos="0 0 -0.125" material="dark"/>
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
              <inertial pos="-0.0532 0.1044 0.0275" mass="3.59" diaginertia="0.0259 0.0196 0.0283"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom name="link4_housing" class="housing" size="0.058 0.06"/>
              <geom name="link4_vis" class="link" fromto="0 0 0 -0.0825 0.1 0" size="0.054"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
                <inertial pos="-0.0120 0.0411 -0.0384" mass="1.23" diaginertia="0.0355 0.0295 0.0086"/>
                <joint name="joint5" range="-2.8973 2.8973"/>
                <geom name="link5_vis" class="link" fromto="0 0 -0.27 0 0 -0.05" size="0.05"/>
                <geom name="link5_wrist" class="link" fromto="0 0.0 -0.04 0 0.07 -0.04" size="0.045"/>
                <geom name="link5_ring" type="cylinder" size="0.052 0.005" pos="0 0 -0.2" material="dark"/>
                <body name="link6" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                  <inertial pos="0.0601 -0.0141 -0.0105" mass="1.67" diaginertia="0.0020 0.0044 0.0054"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom name="link6_housing" class="housing" size="0.052 0.05"/>
                  <geom name="link6_vis" class="link" fromto="0 0 0 0.088 0 0" size="0.048"/>
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                    <inertial pos="0.0105 -0.0043 0.0616" mass="0.74" diaginertia="0.0125 0.0100 0.0048"/>
                    <joint name="joint7" range="-2.8973 2.8973"/>
                    <geom name="link7_housing" class="housing" size="0.048 0.03" pos="0 0 0.0"/>
                    <geom name="link7_vis" type="cylinder" size="0.042 0.035" pos="0 0 0.065" material="white"/>
                    <geom name="flange" type="cylinder" size="0.032 0.008" pos="0 0 0.1" material="dark"/>
                    <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343" gravcomp="1">
                      <inertial pos="-0.01 0 0.03" mass="0.73" diaginertia="0.0010 0.0025 0.0017"/>
                      <geom name="hand_neck" type="cylinder" size="0.03 0.012" pos="0 0 0.012" material="white"/>
                      <geom name="hand_col" type="box" size="0.022 0.095 0.026" pos="0 0 0.045" material="white"/>
                      <geom name="hand_band" type="box" size="0.0225 0.0955 0.004" pos="0 0 0.058" material="dark"/>
                      <geom name="finger_left" type="box" size="0.011 0.006 0.0225" pos="0 0.0075 0.0825" material="dark"/>
                      <geom name="finger_right" type="box" size="0.011 0.006 0.0225" pos="0 -0.0075 0.0825" material="dark"/>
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
      <site name="goal" type="sphere" size="0.02" rgba="1 0 0 0.4"/>
      <geom name="goal_marker" type="sphere" size="0.05" material="goal"/>
      <geom name="goal_disc" type="cylinder" size="0.05 0.0008" pos="0 0 -0.0188" material="goal_disc"/>
    </body>

    <body name="object" pos="0.6 0 0.02">
      <freejoint name="object"/>
      <geom name="object" type="box" size="0.02 0.02 0.02" mass="1" material="cube"/>
    </body>
  </worldbody>
</mujoco>
