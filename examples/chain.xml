<!-- A spatial hinge/slide chain for the engine tests (tests/test_engines.py): oblique axes, offset
     mass centres, full inertia tensors, joint damping, stiffness with a spring reference, armature,
     a keyframe; no actuators, contacts off. -->
<mujoco model="chain">
  <option timestep="0.001" integrator="RK4">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="link1" pos="0 0 1">
      <joint name="swing" type="hinge" axis="0 0.6 0.8" pos="0 0 0" damping="0.3" armature="0.02"/>
      <inertial pos="0.1 0.2 -0.35" mass="2.0" fullinertia="0.12 0.09 0.05 0.01 -0.02 0.015"/>
      <geom type="capsule" fromto="0 0 0 0.2 0.4 -0.7" size="0.04"/>
      <body name="carriage" pos="0.2 0.4 -0.7" quat="0.9238795 0.3826834 0 0">
        <joint name="slide" type="slide" axis="1 0 0.3" stiffness="40" springref="0.05" damping="0.8"/>
        <inertial pos="0.05 0 -0.02" mass="1.2" fullinertia="0.02 0.03 0.025 0.002 0 -0.004"/>
        <geom type="box" size="0.1 0.05 0.05"/>
        <body name="link3" pos="0.1 0 -0.1">
          <joint name="tilt" type="hinge" axis="1 0 0" pos="0 0 0.05" stiffness="2.0" damping="0.05"/>
          <inertial pos="0 0.15 -0.3" mass="0.8" fullinertia="0.03 0.01 0.025 0.004 0.001 -0.003"/>
          <geom type="capsule" fromto="0 0 0 0 0.3 -0.6" size="0.03"/>
        </body>
      </body>
    </body>
  </worldbody>
  <keyframe>
    <key name="start" qpos="0.4 0.1 -0.6" qvel="0.5 -0.2 1.0"/>
  </keyframe>
</mujoco>
