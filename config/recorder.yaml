# Parameters of the demonstration recorder (ros2 run klwind_ros recorder --ros-args --params-file ...).
recorder:
  ros__parameters:
    output_dir: bags                 # bags are created here, never overwritten
    bag_name: ''                     # default: klwind_<YYYYmmdd_HHMMSS>
    joint_states_topic: /robot/joint_states
    topics: ['']                     # extra topics, e.g. ['/klwind/band']
    qos_reliability: auto            # auto | reliable | best_effort
    queue_depth: 5000                # messages
    flush_period_s: 1.0              # s; a SIGKILL loses at most this much
    duration_s: 0.0                  # s from the first message; 0 records until stopped
    status_period_s: 5.0             # s between count reports
    recording: true                  # set false to start paused; toggle to start/stop
