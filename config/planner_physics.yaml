# The planner's settings for a model of the physics demonstrations (bags/physics, issue 16):
# the physics world profile's (config/profiles.yaml). The trainer writes them into the header of
# a model of those demonstrations, and the planner, simulate and the main job read them from
# there: `ros2 run klwind_ros planner --ros-args -p model:=model.npz -p windings:=1` runs a
# physics model with them, no params file needed (an explicit parameter still wins). As a
# params file, this gives them to another model.
# Only what differs from config/planner.yaml.
# Why (figures: docs/findings.md, a row per setting):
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
    # with the GLI cost only at the end (and over the settle) the policy put the plunge as late
    # as the horizon allowed: it waited where the hand distance matched H_ref (at the start,
    # or halfway through the plunge at 0.20 m) and wound at 14 to 16 s of 17, so a lagging
    # arm missed it (held-out 1:0.30 over DDS). At 1, a tick one winding short costs about a
    # nat, the scale of the log transition probabilities: every H_ref from 0.21 to 0.45 m
    # winds by 7.1 s; 0.1 still left 0.21 and 0.24 to 15 s, 3 never wound (docs/findings.md)
    weight_gli_running: 1.0
    # rad: the default 0.05 widens the belief filter (it lets the belief reach every branch in
    # the kinematic world); here it cost the one case the GLI feedback decides: with 0.02 the
    # band started wound once was wound a second time with the feedback on. The running GLI
    # cost above winds every H_ref early without it (docs/findings.md, "The late plunge")
    filter_sd_rad: 0.0
    # the hand-distance shift waits for the winding: here the band is wound by the plunge at
    # its own hand distance, and the demonstrations move to theirs after it. Shifted from the
    # start (the kinematic default) the core closed loop ended within 1 cm of H_ref but wound
    # only 4 of 9 H_ref from 0.21 to 0.45 m (9 of 9 without the shift, and with it waiting);
    # bench/physics_closed_loop.py, docs/findings.md, "The shift waits for the winding"
    hand_shift_when_wound: true
    # s: a band whose outer turn is pulled off once wound (core.band.physics.BandTug) keeps the
    # belief on the wound states (the joints outweigh the GLI: no demonstration was unwound at
    # that pose) and ends unwound with the GLI feedback alone; restarting the policy from the
    # states at the measured count after 1 s of disagreement runs the plunge again (it winds
    # again after a tug at one time of six from 9 to 14 s: docs/findings.md, "A band
    # pulled unwound"), and starts a band already wound once from the wound states (1.81, no event;
    # 1.85 after a detour to 2.34 without). No restart in the other 8 conditions of
    # bench/physics_feedback.py
    gli_restart_s: 1.0
