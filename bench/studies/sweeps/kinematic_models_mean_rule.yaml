# issue 32, deliver 1: the kinematic defaults before 2026-12-24 (the expected pose, no
# push). Copy out/sweep_kinematic/models into the new folder first to reuse the twelve models.
#   .venv/bin/python -m klwind_ros.sweep bench/studies/sweeps/kinematic_models_mean_rule.yaml --out out/sweep_kinematic_mean_rule
world: kinematic
states: [1000, 2000, 3000, 4000]
seeds: [0, 1, 2]
conditions: [all]
controllers: [kl]
settings: {command_by_precision: false, stall_push_s: 0.0}
