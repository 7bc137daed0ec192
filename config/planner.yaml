# Parameters of the planner (ros2 run klwind_ros planner --ros-args --params-file ...).
# The settings (all but the first and the last nine) are klwind_ros.core.control.config's
# PlannerConfig: its defaults, checked by test/test_controller.py. All of them but
# control_rate_hz, velocity_scale, stale_timeout_s, servo_lag_s and servo_lag_margin_rad can be
# changed at run time (the policy is solved again); those five (the arm's limits), model, the
# interface, the topics and the band limits cannot.
# docs/results.md has the figures these defaults give on the mock Baxter.
planner:
  ros__parameters:
    model: model.npz                 # the trainer's output
    windings: 0                      # 1 or 2: w_ref from the model's measured levels; 0: w_ref
    w_ref: 2.9                       # target GLI at the end of the horizon
    H_ref: 0.35                      # m, target hand distance
    horizon: 1000                    # ticks at the model rate (paper: T = 1000; 100 Hz: 10 s)
    weight_hand: 50.0                # running cost weight on (H_ref - H)^2, per m^2
    weight_gli: 2000.0               # terminal cost weight on (w_ref - w)^2
    weight_gli_running: 0.0          # running cost weight on (w_ref - w)^2 per tick (0: paper)
    settle_ticks: 150                # reach w_ref this many ticks before the end and hold it
    lookahead: 15                    # ticks: command the expected pose this far ahead
    gli_feedback: true               # filter the belief with the measured GLI
    gli_sigma: 0.1                   # trust in the measured GLI (std of its likelihood)
    gli_restart_s: 0.0               # s, restart the policy when the band's windings differ from the belief's this long (0: never)
    filter_sd_rad: 0.05              # rad, measurement spread added in the belief filter
    hand_shift_max_m: 0.05           # m, largest shift of the demonstrated poses toward H_ref
    hand_shift_when_wound: false     # shift only once the belief is at the target's windings
    stall_push_s: 0.5                # s, follow the policy's prediction when the command stands still though the states expect motion (0: never)
    command_by_precision: true       # weigh the predicted states' poses by mass / variance (false: by mass, the expected pose)
    observe_velocities: false        # filter with joint positions only (see core.control.executor)
    velocity_scale: 0.5              # fraction of the URDF velocity limits commands may use
    control_rate_hz: 0.0             # Hz, control ticks (0: the model rate; 100 for a 1 kHz model)
    stale_timeout_s: 0.2             # s, no command while joint states are older
    servo_lag_s: 0.15                # s, the arm's lag behind its commands (beyond it: start again from the measured pose)
    servo_lag_margin_rad: 0.05       # rad, noise and steady tracking error on top of that lag
    command_interface: joint_state   # joint_state | baxter | float64_array | trajectory
    command_topic: ''                # default per interface
    joint_states_topic: /robot/joint_states
    band_topic: klwind/band          # relative: moves with the node's namespace
    band_frame_id: base              # band polygons in another frame are refused
    band_max_vertices: 500           # band polygons with more vertices are refused
    band_timeout_s: 0.5              # s, a band polygon older than this is not used
    autostart: true                  # configure and activate at start (false: lifecycle services)
