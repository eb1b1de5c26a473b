<mujoco model="two_link">
  <!-- Tiny test scene for the simulator layer: a floating box with one actuated hinge. -->
  <option timestep="0.002" integrator="implicitfast"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="base" pos="0 0 0.3">
      <freejoint name="root"/>
      <geom type="box" size="0.1 0.1 0.05" mass="2"/>
      <site name="imu"/>
      <body name="arm" pos="0.1 0 0">
        <joint name="hinge" type="hinge" axis="0 1 0" range="-1 1"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.3"/>
        <site name="tip" pos="0.2 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="hinge" joint="hinge" kp="20" kv="1" forcerange="-5 5" forcelimited="true"/>
  </actuator>
  <sensor>
    <framepos name="tip_pos" objtype="site" objname="tip"/>
    <gyro name="imu_gyro" site="imu"/>
  </sensor>
  <keyframe>
    <key name="home" qpos="0 0 0.06 1 0 0 0 0.3" ctrl="0.3"/>
  </keyframe>
</mujoco>
