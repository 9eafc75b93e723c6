<!-- AntReach: a four-legged ant in a walled 15 m × 15 m arena, written for this project.
     Torso: a 0.25 m sphere; each leg: a hip (yaw) and an ankle (pitch) hinge, 8 motors in all.
     The goal marker is moved by the environment; the env sets the motors' gear (env.motor_gear, default 30). -->
<mujoco model="ant_reach">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.01" integrator="RK4"/>
  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom conaffinity="0" condim="3" density="5.0" friction="1 0.5 0.5" margin="0.01" rgba="0.8 0.6 0.4 1"/>
    <motor ctrllimited="true" ctrlrange="-1 1" gear="30"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.3 0.35 0.4" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="15 15" reflectance="0.1"/>
    <material name="wall" rgba="0.55 0.55 0.6 1"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 20" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" size="7.5 7.5 0.1" material="grid" conaffinity="1" condim="3"/>
    <geom name="wall_north" type="box" pos="0 7.6 0.5" size="7.7 0.1 0.5" material="wall" conaffinity="1"/>
    <geom name="wall_south" type="box" pos="0 -7.6 0.5" size="7.7 0.1 0.5" material="wall" conaffinity="1"/>
    <geom name="wall_east" type="box" pos="7.6 0 0.5" size="0.1 7.5 0.5" material="wall" conaffinity="1"/>
    <geom name="wall_west" type="box" pos="-7.6 0 0.5" size="0.1 7.5 0.5" material="wall" conaffinity="1"/>
    <site name="goal" type="sphere" pos="0 0 0.5" size="0.4" rgba="1 0.2 0.2 0.35"/>
    <body name="torso" pos="0 0 0.6">
      <camera name="track" mode="trackcom" pos="0 -6 4" xyaxes="1 0 0 0 0.6 0.8"/>
      <freejoint name="root"/>
      <geom name="torso" type="sphere" size="0.25"/>
      <body name="leg_front_left" pos="0.2 0.2 0">
        <joint name="hip_front_left" type="hinge" axis="0 0 1" range="-30 30"/>
        <geom type="capsule" fromto="0 0 0 0.2 0.2 0" size="0.08"/>
        <body pos="0.2 0.2 0">
          <joint name="ankle_front_left" type="hinge" axis="-1 1 0" range="45 85"/>
          <geom type="capsule" fromto="0 0 0 0.4 0.4 0" size="0.08"/>
        </body>
      </body>
      <body name="leg_front_right" pos="-0.2 0.2 0">
        <joint name="hip_front_right" type="hinge" axis="0 0 1" range="-30 30"/>
        <geom type="capsule" fromto="0 0 0 -0.2 0.2 0" size="0.08"/>
        <body pos="-0.2 0.2 0">
          <joint name="ankle_front_right" type="hinge" axis="1 1 0" range="-85 -45"/>
          <geom type="capsule" fromto="0 0 0 -0.4 0.4 0" size="0.08"/>
        </body>
      </body>
      <body name="leg_back_left" pos="-0.2 -0.2 0">
        <joint name="hip_back_left" type="hinge" axis="0 0 1" range="-30 30"/>
        <geom type="capsule" fromto="0 0 0 -0.2 -0.2 0" size="0.08"/>
        <body pos="-0.2 -0.2 0">
          <joint name="ankle_back_left" type="hinge" axis="-1 1 0" range="-85 -45"/>
          <geom type="capsule" fromto="0 0 0 -0.4 -0.4 0" size="0.08"/>
        </body>
      </body>
      <body name="leg_back_right" pos="0.2 -0.2 0">
        <joint name="hip_back_right" type="hinge" axis="0 0 1" range="-30 30"/>
        <geom type="capsule" fromto="0 0 0 0.2 -0.2 0" size="0.08"/>
        <body pos="0.2 -0.2 0">
          <joint name="ankle_back_right" type="hinge" axis="1 1 0" range="45 85"/>
          <geom type="capsule" fromto="0 0 0 0.4 -0.4 0" size="0.08"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="hip_front_left"/>
    <motor joint="ankle_front_left"/>
    <motor joint="hip_front_right"/>
    <motor joint="ankle_front_right"/>
    <motor joint="hip_back_left"/>
    <motor joint="ankle_back_left"/>
    <motor joint="hip_back_right"/>
    <motor joint="ankle_back_right"/>
  </actuator>
</mujoco>
