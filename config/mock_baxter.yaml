# Parameters of the mock Baxter (ros2 run klwind_ros mock_baxter --ros-args --params-file ...).
mock_baxter:
  ros__parameters:
    mode: servo                      # servo | replay
    joint_states_topic: /robot/joint_states
    # servo mode
    publish_rate_hz: 100.0           # Hz, 1 to 1000 (the real robot: 100 Hz by default)
    command_topic: /robot/limb/right/joint_command   # sensor_msgs/JointState names + positions
    initial_right: [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]   # rad, s0 s1 e0 e1 w0 w1 w2
    initial_left: [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0]    # rad, held
    time_constant_s: 0.05            # s, first-order lag of the position servo
    velocity_scale: 1.0              # fraction of the URDF velocity limits
    command_timeout_s: 0.2           # s, hold when commands stop (as the real robot)
    publish_grippers: true           # one-name gripper messages at 10 Hz, as the real robot
    # replay mode
    bag: ''                          # bag directory or .mcap file
    rate_factor: 1.0                 # speed-up of the recorded timing
    loop: false
    wait_for_subscribers: 0          # start once this many subscribers are matched
    exit_when_done: false
