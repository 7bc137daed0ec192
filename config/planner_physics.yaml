# The planner's settings for a model of the physics demonstrations (bags/physics, issue 16):
#   ros2 run klwind_ros planner --ros-args --params-file config/planner.yaml \
#       --params-file config/planner_physics.yaml -p model:=model.npz -p windings:=1
# Only what differs from config/planner.yaml; the main job's --world physics uses these.
# Why (figures: docs/results.md, "The planner on the physics demonstrations"):
planner:
  ros__parameters:
    # the demonstrations last 14 to 19 s (the plunge, then the move to their hand distance):
    # with the default 10 s the horizon ends in the middle of the plunge
    horizon: 1700
    # the mock's servo lags about 0.05 s (5 ticks at 100 Hz): a target that far ahead moves
    # the arm at the demonstrated speed (core/control/executor.py). With the kinematic
    # default, 15, the arm runs ahead of the plunge's settle and roll, stops in the middle of
    # it and jumps to its end near the horizon: 2 of 4 H_ref wound, against 4 of 4 with 5
    lookahead: 5
