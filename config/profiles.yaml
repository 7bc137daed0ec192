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
    physics_file: null                # no MuJoCo band
    planner_file: null                # the planner's defaults (config/planner.yaml)
    states: 2000                      # the paper's
    case_s: 13.0                      # a closed-loop case: the horizon is 10 s
    two_winding_case_s: 13.0
    robustness_windings: null         # the robustness rows as each asks (two windings)
    baselines: kinematic              # job.baselines.CONDITIONS
  physics:
    world: physics                    # the MuJoCo band
    demonstrations: bags/physics      # five wind once with the plunge, five twice
    physics_file: plunge.yaml         # the bladed object and the fork (scene.yaml's physics
                                      # with this file's physics: on top)
    planner_file: planner_physics.yaml   # why each setting differs: that file
    # The set is three times the one-winding set's 8,700 samples (26,000: the two-winding
    # demonstrations are twice as long), and at 2000 the plunge is too coarse to follow (in
    # the core loop one winding at H_ref 0.35 and 0.40 m did not wind; both did at 4000).
    # The two-winding set of 2026-12-18 stalled at 4000 and winds the whole grid at 6000. Not a plateau: over
    # ten models of 3000 to 8000 states and seeds 0 to 2, 4 wind every grid case in the core
    # loop (docs/results.md, "Twelve models per world")
    states: 6000
    case_s: 20.0                      # the demonstrations last 16 to 19 s, the horizon 17 s
    # two windings: the planner winds twice by 14 to 16 s in the core loop, and the hand then
    # still has to reach H_ref
    two_winding_case_s: 25.0
    robustness_windings: 1            # to keep the main job's time
    baselines: physics                # job.baselines.PHYSICS_CONDITIONS
