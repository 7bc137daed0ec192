# World profiles (klwind_ros.data.profiles): what belongs to each world's demonstrations. The
# trainer writes the profile of the world its bags were made in (their demos.json says which)
# into the model file's header, with the physics those bags were made in and the planner
# settings below; the planner node, simulate, the main job and the benches read it from there,
# so `planner --ros-args -p model:=M` and `simulate --model M` run a model with its own world
# and settings. An explicit parameter (or flag) still wins. Bags with no demos.json (a real
# robot's recordings) get the kinematic profile: the planner's plain defaults.
profiles:
  kinematic:
    world: kinematic                  # the kinematic winding world (a fast test double)
    demonstrations: bags              # the shipped set, from the package's root
    heldout_demonstrations: null      # the robustness row teaches a seed-100 set itself
    physics_file: null                # no MuJoCo band
    band_resolution: null
    planner_file: null                # the planner's defaults (config/planner.yaml)
    states: 2000                      # the paper's
    case_s: 13.0                      # a closed-loop case: the horizon is 10 s
    two_winding_case_s: 13.0
    robustness_windings: null         # the robustness rows as each asks (two windings)
    baselines: kinematic              # job.baselines.CONDITIONS
    case_start: first                 # the demonstrations all start at one pose (0.29 m)
  physics:
    world: physics                    # the MuJoCo band
    # wound at their own hand distance (issue 29): five once, five twice, at 80 nodes; the
    # earlier set, bags/physics, all wound at about 0.30 m at 48 nodes
    demonstrations: bags/physics_by_hand
    # the robustness row of a second set: six from seed 100, taught as the ten
    heldout_demonstrations: bags/physics_by_hand_heldout
    physics_file: plunge.yaml         # the bladed object and the fork (scene.yaml's physics
                                      # with this file's physics: on top)
    # the band of the demonstrations above: 80 nodes at 0.5 ms, the coarsest at which the
    # two windings hold at 96 and 128 nodes too (docs/physics_world.md); the file's 48 @ 1 ms
    # stays the fast world of the tests
    band_resolution: 80@0.5
    planner_file: planner_physics.yaml   # why each setting differs: that file
    # The set is three times the kinematic set's samples (24,851: the two-winding
    # demonstrations are twice as long; 5,621 states after pruning). Chosen on the earlier
    # set (bags/physics): at 2000 the plunge was too coarse to follow, at 4000 its two
    # windings stalled, at 6000 it wound the whole grid; not a plateau: over ten models of
    # 3000 to 8000 states and seeds 0 to 2, 4 wound every grid case in the core loop
    # (docs/results.md, "Twelve models per world"). Not chosen again on this set.
    states: 6000
    case_s: 20.0                      # the demonstrations last 15.5 to 16.2 s, the horizon 17
    # two windings: the twice-wound demonstrations last 33 to 34 s (accelerations within
    # 10 rad/s^2); from 0.20 m the planner's second winding ends at 24.3 s in the core loop,
    # and a 25-s case over DDS ended before it (GLI 1.85, 2026-12-25)
    two_winding_case_s: 40.0
    robustness_windings: 1            # to keep the main job's time
    baselines: physics                # job.baselines.PHYSICS_CONDITIONS
    # each demonstration starts hooked at its own hand distance (0.20 to 0.37 m) and winds
    # there: a case starts as the one nearest its H_ref does, the arm brought to H_ref before
    # the task (the paper's Fig. 6b tracks H_ref from the start); from the first one's 0.20 m
    # a case at 0.35 m spends its first 5 s on the approach (RMSE 6.7 cm, 2026-12-25)
    case_start: nearest_hand
