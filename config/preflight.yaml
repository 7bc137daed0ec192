# Parameters of the preflight (ros2 run klwind_ros preflight --ros-args --params-file ...):
# checks a live robot (or the mock) against what the planner needs, prints one table, exits 1
# on a failure. It publishes nothing.
preflight:
  ros__parameters:
    model: ''                        # the model the planner will run; empty: the default model
    scene_file: ''                   # default: the package's config/scene.yaml
    command_interface: joint_state   # joint_state | baxter | float64_array | trajectory
    command_topic: ''                # default per interface
    joint_states_topic: /robot/joint_states
    band_topic: /klwind/band
    listen_s: 3.0                    # s of listening after the first joint state
    wait_s: 20.0                     # s to wait in all (the first joint state, the band)
    min_joint_rate_hz: 50.0          # Hz (the Baxter publishes 100 Hz)
    start_tolerance_rad: 0.15        # rad, right arm to the model's nearest start state
    left_tolerance_rad: 0.05         # rad, left arm to left_hold (config/poses.yaml)
    band: true                       # false: no band sensor (no GLI feedback)
    min_band_rate_hz: 10.0           # Hz
    band_frame_id: base
