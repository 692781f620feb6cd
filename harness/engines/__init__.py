"""Other engines' models and runs: MJCF/URDF files as cases (:mod:`harness.engines.mjcf`, read
with MuJoCo's compiler) and the trajectories of MuJoCo runs in the ``check`` column contract
(:mod:`harness.engines.mujoco_run`)."""
