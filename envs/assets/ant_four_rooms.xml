<mujoco model="ant_four_rooms">
  <compiler angle="degree" autolimits="true" />
  <option timestep="0.02" integrator="RK4" />
  <default>
    <joint armature="1" damping="1" />
    <geom density="5" friction="1 0.5 0.5" condim="3" contype="1" conaffinity="0" rgba="0.8 0.6 0.4 1" />
    <motor ctrlrange="-1 1" gear="15" />
  </default>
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
    <body name="torso" pos="0 0 0.75">
      <joint name="root" type="free" armature="0" damping="0" />
      <geom name="torso_geom" type="sphere" size="0.25" />
      <body name="leg_1" pos="0 0 0">
        <geom name="aux_1_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0" />
        <body name="aux_1" pos="0.2 0.2 0">
          <joint name="hip_1" type="hinge" axis="0 0 1" range="-30 30" />
          <geom name="leg_1_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0" />
          <body name="foot_1" pos="0.2 0.2 0">
            <joint name="ankle_1" type="hinge" axis="-1 1 0" range="30 70" />
            <geom name="ankle_1_geom" type="capsule" size="0.08" fromto="0 0 0 0.4 0.4 0" />
          </body>
        </body>
      </body>
      <body name="leg_2" pos="0 0 0">
        <geom name="aux_2_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0" />
        <body name="aux_2" pos="-0.2 0.2 0">
          <joint name="hip_2" type="hinge" axis="0 0 1" range="-30 30" />
          <geom name="leg_2_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0" />
          <body name="foot_2" pos="-0.2 0.2 0">
            <joint name="ankle_2" type="hinge" axis="1 1 0" range="-70 -30" />
            <geom name="ankle_2_geom" type="capsule" size="0.08" fromto="0 0 0 -0.4 0.4 0" />
          </body>
        </body>
      </body>
      <body name="leg_3" pos="0 0 0">
        <geom name="aux_3_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0" />
        <body name="aux_3" pos="-0.2 -0.2 0">
          <joint name="hip_3" type="hinge" axis="0 0 1" range="-30 30" />
          <geom name="leg_3_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0" />
          <body name="foot_3" pos="-0.2 -0.2 0">
            <joint name="ankle_3" type="hinge" axis="-1 1 0" range="-70 -30" />
            <geom name="ankle_3_geom" type="capsule" size="0.08" fromto="0 0 0 -0.4 -0.4 0" />
          </body>
        </body>
      </body>
      <body name="leg_4" pos="0 0 0">
        <geom name="aux_4_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0" />
        <body name="aux_4" pos="0.2 -0.2 0">
          <joint name="hip_4" type="hinge" axis="0 0 1" range="-30 30" />
          <geom name="leg_4_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0" />
          <body name="foot_4" pos="0.2 -0.2 0">
            <joint name="ankle_4" type="hinge" axis="1 1 0" range="30 70" />
            <geom name="ankle_4_geom" type="capsule" size="0.08" fromto="0 0 0 0.4 -0.4 0" />
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="hip_1" joint="hip_1" />
    <motor name="ankle_1" joint="ankle_1" />
    <motor name="hip_2" joint="hip_2" />
    <motor name="ankle_2" joint="ankle_2" />
    <motor name="hip_3" joint="hip_3" />
    <motor name="ankle_3" joint="ankle_3" />
    <motor name="hip_4" joint="hip_4" />
    <motor name="ankle_4" joint="ankle_4" />
  </actuator>
</mujoco>
