<!-- A ball-joint pendulum carrying a hinged flap, and a free tumbling body: MuJoCo's ball and free
     joints as three angles (and three positions) in the harness (docs/engines.md). -->
<mujoco model="tumbler">
  <option timestep="0.001" integrator="RK4"><flag contact="disable"/></option>
  <worldbody>
    <body name="bob" pos="0 0 2">
      <joint name="pivot" type="ball" pos="0 0 0.1"/>
      <inertial pos="0.05 0.02 -0.6" mass="1.5" fullinertia="0.06 0.05 0.02 0.004 -0.003 0.002"/>
      <body name="flap" pos="0 0 -0.8">
        <joint name="hinge" type="hinge" axis="0.3 1 0" damping="0.02"/>
        <inertial pos="0.1 0 -0.05" mass="0.4" diaginertia="0.004 0.003 0.0025"/>
      </body>
    </body>
    <body name="brick" pos="1 0 3" quat="0.95 0.1 0.2 0.2">
      <freejoint name="brick"/>
      <inertial pos="0 0 0" mass="2" fullinertia="0.03 0.025 0.015 0.002 0.001 -0.001"/>
    </body>
  </worldbody>
  <keyframe>
    <key qpos="0.9 0.3 0.2 0.1  0.5   1 0 3 0.95 0.1 0.2 0.2" qvel="0.4 -1.0 0.8  1.5   0.3 0 2  3 -2 5"/>
  </keyframe>
</mujoco>
