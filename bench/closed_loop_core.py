"""The paper's grid in the core closed loop (klwind_ros.core.simulation): results and speed.

  .venv/bin/python bench/closed_loop_core.py MODEL.npz [--seconds 13]

For each grid case: windings reached, abs(w_T - w_ref), hand-distance RMSE, and the wall time
of the backward pass and of the simulated run, with the ratio of simulated to wall time. The
same loop over DDS is the main job (python -m klwind_ros.pipeline).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros import bagio, model_file  # noqa: E402
from klwind_ros.core.joints import RIGHT_ARM  # noqa: E402
from klwind_ros.core.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.core.klcontrol import quadratic_costs, solve  # noqa: E402
from klwind_ros.core.scene import load_scene  # noqa: E402
from klwind_ros.core.simulation import simulate  # noqa: E402
from klwind_ros.core.teacher import LEFT_HOLD  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('model', type=Path)
    parser.add_argument('--seconds', type=float, default=13.0)
    args = parser.parse_args()
    m = model_file.load(args.model)
    geom = load_scene(REPO / 'config' / 'scene.yaml')
    kin = BaxterKinematics()
    start = bagio.read_joint_states(REPO / 'bags' / 'demo_00', RIGHT_ARM).position[0]
    rate = float(m.header['rate_hz'])
    print(f'model {args.model}: K = {m.n_states}, {m.hmm.transmat_.nnz} transitions')
    print('| case | windings | abs(w_T - w_ref) | RMSE (cm) | solve (s) | run (s) | '
          'simulated / wall |')
    print('|---|---|---|---|---|---|---|')
    for windings in (1, 2):
        for hand_ref in (0.20, 0.35, 0.45):
            w_ref = m.levels['single' if windings == 1 else 'double']
            q, g = quadratic_costs(m.state_hand_distance_m, m.state_gli, hand_ref, w_ref,
                                   50.0, 2000.0)
            t0 = time.perf_counter()
            policy = solve(m.hmm.transmat_, q, g, 1000, settle=150)
            t1 = time.perf_counter()
            run = simulate(m.hmm, policy, geom, start, np.array(LEFT_HOLD), rate,
                           args.seconds, m.state_gli, 15, kin=kin)
            t2 = time.perf_counter()
            print(f'| {windings}:{hand_ref:.2f} | {run.windings(m.levels)} | '
                  f'{abs(run.gli[-1] - w_ref):.3f} | {100 * run.hand_rmse_m(hand_ref):.1f} | '
                  f'{t1 - t0:.2f} | {t2 - t1:.2f} | {args.seconds / (t2 - t1):.1f} |',
                  flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
