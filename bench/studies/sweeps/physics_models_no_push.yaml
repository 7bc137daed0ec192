# issue 32, deliver 1: is stall_push_s still needed? physics_models.yaml with it off (the
# precision-weighted command, the default since 2026-12-24, on). Copy out/sweep_physics/models
# into the new folder first to reuse the twelve models.
#   .venv/bin/python -m klwind_ros.sweep bench/studies/sweeps/physics_models_no_push.yaml --out out/sweep_physics_no_push
world: physics
states: [3000, 4000, 6000, 8000]
seeds: [0, 1, 2]
conditions: [all]
controllers: [kl]
settings: {stall_push_s: 0.0}
