# issue 32, deliver 1: the expected pose (command_by_precision false) without the push. Copy
# out/sweep_physics/models into the new folder first to reuse the twelve models.
#   .venv/bin/python -m klwind_ros.sweep bench/studies/sweeps/physics_models_mean_rule_no_push.yaml --out out/sweep_physics_mean_rule_no_push
world: physics
states: [3000, 4000, 6000, 8000]
seeds: [0, 1, 2]
conditions: [all]
controllers: [kl]
settings: {command_by_precision: false, stall_push_s: 0.0}
