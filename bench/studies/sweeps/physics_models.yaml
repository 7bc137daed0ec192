# issue 32: how much the physics results rest on one model. 12 models of the physics
# demonstrations (4 sizes x 3 trainer seeds) through the grid (one and two windings x 0.20,
# 0.35, 0.45 m) and the physics baseline conditions, the KL policy with each model's profile.
#   .venv/bin/python -m klwind_ros.sweep bench/studies/sweeps/physics_models.yaml --out out/sweep_physics
world: physics
states: [3000, 4000, 6000, 8000]
seeds: [0, 1, 2]
conditions: [all]
controllers: [kl]
