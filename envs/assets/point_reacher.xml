<mujoco model="point_reacher">
  <compiler angle="degree" autolimits="true" />
  <option timestep="0.05" integrator="Euler" />
  <worldbody>
    <light name="sun" directional="true" pos="0 0 49" dir="0 0 -1" />
    <geom name="floor" type="plane" size="13.25 13.25 0.1" rgba="0.55 0.6 0.65 1" contype="1" conaffinity="1" />
    <geom name="wall_0" type="box" pos="12 0 0.4" size="0.25 12.25 0.4" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_1" type="box" pos="-12 0 0.4" size="0.25 12.25 0.4" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_2" type="box" pos="0 12 0.4" size="12.25 0.25 0.4" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <geom name="wall_3" type="box" pos="0 -12 0.4" size="12.25 0.25 0.4" rgba="0.35 0.25 0.2 1" contype="1" conaffinity="3" />
    <camera name="top" pos="0 0 32.5315" fovy="45" />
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
