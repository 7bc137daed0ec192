# Named arm poses (rad, s0 s1 e0 e1 w0 w1 w2), read by klwind_ros.data.config.load_poses.
# The mock Baxter starts here, and the core closed loop (python -m klwind_ros.simulate) too.
poses:
  # The demonstrations' common start: rod pointing down at the tool, band hooked, hand
  # distance 0.291 m (the teacher's IK solution, to 1e-4 rad).
  start_right: [0.9847, -0.9955, 0.0971, 1.7551, -0.3685, 0.4501, 0.0]
  # The left arm holding the tool (the teacher's tool pose).
  left_hold: [-0.4929, -0.0783, -0.5989, 1.3891, -0.3813, 0.4769, 0.0]
