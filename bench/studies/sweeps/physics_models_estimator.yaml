# issue 33: the twelve physics models of physics_models.yaml with the planner's GLI feedback
# from the band estimator (the joints alone, as on a real Baxter) instead of the world's band,
# which still decides each cell's outcome.
#   .venv/bin/python -m klwind_ros.sweep bench/studies/sweeps/physics_models_estimator.yaml --out out/sweep_physics_estimator
world: physics
states: [3000, 4000, 6000, 8000]
seeds: [0, 1, 2]
conditions: [all]
controllers: [kl]
feedback: estimator
