# Parameters of the mock Baxter (ros2 run klwind_ros mock_baxter --ros-args --params-file ...).
mock_baxter:
  ros__parameters:
    mode: servo                      # servo | replay
    joint_states_topic: /robot/joint_states
    # servo mode
    publish_rate_hz: 100.0           # Hz, 1 to 1000 (the real robot: 100 Hz by default)
    command_topic: /robot/limb/right/joint_command   # sensor_msgs/JointState names + positions
    # the demonstrations' start: rod pointing down at the tool, hand distance 0.29 m (rad, s0..w2)
    initial_right: [0.9847, -0.9955, 0.0971, 1.7551, -0.3685, 0.4501, 0.0]
    initial_left: [-0.4929, -0.0783, -0.5989, 1.3891, -0.3813, 0.4769, 0.0]   # holds the tool
    time_constant_s: 0.05            # s, first-order lag of the position servo
    velocity_scale: 1.0              # fraction of the URDF velocity limits
    command_timeout_s: 0.2           # s, hold when commands stop (as the real robot)
    publish_grippers: true           # one-name gripper messages at 10 Hz, as the real robot
    # disturbances for robustness studies (servo mode; all off by default)
    position_noise_rad: 0.0          # rad, std of noise on the published right-arm positions
    noise_seed: 0
    command_latency_s: 0.0           # s, commands take effect this much later
    push_at_s: 0.0                   # s after the first command (0: no push)
    push_rad: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # rad, the step of the push
    # band world (both modes): publishes /klwind/band, /klwind/gli, ... (ros/band_topics.py)
    world: kinematic                 # kinematic | physics (a MuJoCo band) | none
    scene_file: ''                   # default: the package's config/scene.yaml
    physics_file: ''                 # physics: overrides, e.g. config/plunge.yaml (the plunge's)
    band_resolution: ''              # physics: NODES@TIMESTEP_MS, e.g. 80@0.5 ('': the files')
    band_start: hooked               # hooked | wound1 | wound2
    band_rate_hz: 100.0
    # replay mode
    bag: ''                          # bag directory or .mcap file
    rate_factor: 1.0                 # speed-up of the recorded timing
    loop: false
    restamp: true                    # false: keep the bag's stamps and bytes (reproducible)
    wait_for_subscribers: 0          # start once this many subscribers are matched
    wait_for_topics: ['']            # ... on these topics too, e.g. ['/klwind/band']
    exit_when_done: false
