# issue 32, deliver 1: the command rule before 2026-12-24, the expected pose
# (command_by_precision false), with the push (as physics_models.yaml was then). Copy
# out/sweep_physics/models into the new folder first to reuse the twelve models.
#   .venv/bin/python -m klwind_ros.sweep bench/studies/sweeps/physics_models_mean_rule.yaml --out out/sweep_physics_mean_rule
world: physics
states: [3000, 4000, 6000, 8000]
seeds: [0, 1, 2]
conditions: [all]
controllers: [kl]
settings: {command_by_precision: false}
