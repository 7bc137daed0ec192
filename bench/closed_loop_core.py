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

from klwind_ros.core.control.config import PlannerConfig  # noqa: E402
from klwind_ros.core.robot.joints import RIGHT_ARM  # noqa: E402
from klwind_ros.core.simulation import run_model  # noqa: E402
from klwind_ros.data import bagio, model_file  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('model', type=Path)
    parser.add_argument('--seconds', type=float, default=13.0)
    args = parser.parse_args()
    m = model_file.load(args.model)
    start = bagio.read_joint_states(REPO / 'bags' / 'demo_00', RIGHT_ARM).position[0]
    print(f'model {args.model}: K = {m.n_states}, {m.hmm.transmat_.nnz} transitions; '
          f'planner defaults {PlannerConfig()}')
    print('| case | windings | abs(w_T - w_ref) | RMSE (cm) | solve (s) | run (s) | '
          'simulated / wall |')
    print('|---|---|---|---|---|---|---|')
    for windings in (1, 2):
        for hand_ref in (0.20, 0.35, 0.45):
            t0 = time.perf_counter()
            run, c = run_model(m, PlannerConfig(windings=windings, H_ref=hand_ref),
                               args.seconds, start_right=start)
            wall = time.perf_counter() - t0 - c.solve_seconds_
            print(f'| {windings}:{hand_ref:.2f} | {run.windings(m.levels)} | '
                  f'{abs(run.gli[-1] - c.w_ref_):.3f} | {100 * run.hand_rmse_m(hand_ref):.1f} | '
                  f'{c.solve_seconds_:.2f} | {wall:.2f} | {args.seconds / wall:.1f} |',
                  flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
