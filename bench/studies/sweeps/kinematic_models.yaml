# issue 32: the same question in the kinematic world: 12 models (4 sizes with the paper's
# 2000 x 3 trainer seeds) through the grid and the kinematic baseline conditions.
#   .venv/bin/python -m klwind_ros.sweep bench/studies/sweeps/kinematic_models.yaml --out out/sweep_kinematic
world: kinematic
states: [1000, 2000, 3000, 4000]
seeds: [0, 1, 2]
conditions: [all]
controllers: [kl]
