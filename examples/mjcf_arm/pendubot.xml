<!-- A pendubot in MJCF: two links hanging in the x-z plane (hinges about y, gravity along -z), the shoulder
     driven by a motor, the elbow passive; the lower link's centre of mass 5 mm beside its line. -->
<mujoco model="pendubot">
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81" integrator="RK4" timestep="0.002"/>
  <worldbody>
    <body name="upper_link" pos="0 0 1">
      <joint name="shoulder" type="hinge" axis="0 1 0" damping="0.01"/>
      <inertial pos="0 0 -0.15" mass="0.8" diaginertia="0.006 0.006 0.0004"/>
      <body name="lower_link" pos="0 0 -0.3">
        <joint name="elbow" type="hinge" axis="0 1 0" damping="0.002"/>
        <inertial pos="0.005 0 -0.14" mass="0.5" diaginertia="0.0035 0.0035 0.0002"/>
        <site name="tip" pos="0 0 -0.3"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder_motor" joint="shoulder" gear="1"/>
  </actuator>
</mujoco>
