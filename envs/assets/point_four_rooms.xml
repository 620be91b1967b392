<mujoco model="point_four_rooms">
  <compiler angle="degree" autolimits="true" />
  <option timestep="0.05" integrator="Euler" />
  <worldbody>
    <light name="sun" directional="true" pos="0 0 34" dir="0 0 -1" />
    <geom name="floor" type="plane" size="9.5 9.5 0.1" rgba="0.55 0.6 0.65 1" contype="1" conaffinity="1" />
    <geom name="wall_0" type="box" pos="8.25 0 1" size="0.25 8.5 1" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_1" type="box" pos="-8.25 0 1" size="0.25 8.5 1" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_2" type="box" pos="0 8.25 1" size="8.5 0.25 1" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_3" type="box" pos="0 -8.25 1" size="8.5 0.25 1" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_4" type="box" pos="0 0 1" size="0.5 3.5 1" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_5" type="box" pos="0 0 1" size="3.5 0.5 1" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_6" type="box" pos="7.25 0 1" size="0.75 0.5 1" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_7" type="box" pos="-7.25 0 1" size="0.75 0.5 1" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_8" type="box" pos="0 7.25 1" size="0.5 0.75 1" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_9" type="box" pos="0 -7.25 1" size="0.5 0.75 1" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <camera name="top" pos="0 0 22.5729" fovy="45" />
    <body name="point" pos="0 0 0.25">
      <joint name="slide_x" type="slide" axis="1 0 0" damping="1" />
      <joint name="slide_y" type="slide" axis="0 1 0" damping="1" />
      <geom name="point_geom" type="sphere" size="0.25" mass="0.25" rgba="0.85 0.3 0.2 1" contype="2" conaffinity="0" condim="3" />
    </body>
  </worldbody>
  <actuator>
    <motor name="force_x" joint="slide_x" ctrlrange="-1 1" gear="2" />
    <motor name="force_y" joint="slide_y" ctrlrange="-1 1" gear="2" />
  </actuator>
</mujoco>
