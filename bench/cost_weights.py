"""Cost-weight sensitivity: the paper's grid in the core closed loop over weight_hand x
weight_gli (issue 11, item 4).

  .venv/bin/python bench/cost_weights.py [MODEL.npz] [--hand 1 5 50 500]
      [--gli 1 20 200 2000 20000] [--workers 2] [--json out.json]

For every pair of weights, the six cases of the paper's grid (one and two windings x H_ref
0.20, 0.35, 0.45 m) run closed loop in the core (the planner's controller, the mock's arm,
the kinematic winding world, 13 s from the demonstrations' start), with every other setting
at its default. Per pair: cases that meet the targets (the intended count, abs(w_T - w_ref)
<= 0.15, RMSE <= 3 cm), the windings reached per case, the worst abs(w_T - w_ref) and the
worst and mean hand-distance RMSE. MODEL defaults to the default model (the shipped
demonstrations, trained and cached as the tests do).
"""
from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros.core.control.config import PlannerConfig  # noqa: E402
from klwind_ros.job.cases import TARGETS  # noqa: E402

GRID = [(w, h) for h in (0.20, 0.35, 0.45) for w in (1, 2)]
_MODEL = {}


def _load(path: str | None):
    if 'model' not in _MODEL:
        from klwind_ros.data import model_file
        from klwind_ros.data.default_model import default_model
        _MODEL['model'] = (model_file.load(path) if path
                           else default_model(log=lambda line: None)[0])
    return _MODEL['model']


def run_pair(args) -> dict:
    """The six grid cases at one pair of weights (in a worker process)."""
    from klwind_ros.core.simulation import run_model
    path, weight_hand, weight_gli = args
    model = _load(path)
    cases = []
    for windings, hand_ref in GRID:
        config = PlannerConfig(windings=windings, H_ref=hand_ref, weight_hand=weight_hand,
                               weight_gli=weight_gli).scaled_to(float(model.header['rate_hz']))
        run, ctrl = run_model(model, config)
        reached = run.windings(model.levels)
        error = float(abs(run.gli[-1] - ctrl.w_ref_))
        rmse = float(run.hand_rmse_m(hand_ref))
        cases.append({'windings': windings, 'H_ref_m': hand_ref, 'reached': int(reached),
                      'gli_error': error, 'hand_rmse_m': rmse,
                      'meets': bool(reached == windings and error <= TARGETS['gli_error']
                                    and rmse <= TARGETS['hand_rmse_m'])})
    return {'weight_hand': weight_hand, 'weight_gli': weight_gli, 'cases': cases}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('model', nargs='?', help='model file (default: the default model)')
    parser.add_argument('--hand', type=float, nargs='+', default=[1, 5, 50, 500],
                        help='weight_hand values, per m^2')
    parser.add_argument('--gli', type=float, nargs='+', default=[1, 20, 200, 2000, 20000],
                        help='weight_gli values')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--json', type=Path, help='also write the results here')
    args = parser.parse_args()
    _load(args.model)                  # build (or read) the model once, before the workers
    pairs = [(args.model, h, g) for h, g in itertools.product(args.hand, args.gli)]
    t0 = time.monotonic()
    with ProcessPoolExecutor(args.workers) as pool:
        results = []
        for r in pool.map(run_pair, pairs):
            results.append(r)
            print(f'  weight_hand {r["weight_hand"]:g}, weight_gli {r["weight_gli"]:g}: '
                  f'{sum(c["meets"] for c in r["cases"])} of {len(GRID)} meet the targets',
                  flush=True)
    print(f'\n{len(pairs)} pairs x {len(GRID)} cases in {time.monotonic() - t0:.0f} s; the '
          'defaults are weight_hand 50, weight_gli 2000\n')
    print('| weight_hand | weight_gli | meet the targets | windings reached (1:0.20 2:0.20 '
          '1:0.35 2:0.35 1:0.45 2:0.45) | worst abs(w_T - w_ref) | RMSE mean / worst (cm) |')
    print('|---|---|---|---|---|---|')
    for r in results:
        c = r['cases']
        rmse = np.array([x['hand_rmse_m'] for x in c]) * 100
        print(f'| {r["weight_hand"]:g} | {r["weight_gli"]:g} | {sum(x["meets"] for x in c)} '
              f'of {len(c)} | {" ".join(str(x["reached"]) for x in c)} | '
              f'{max(x["gli_error"] for x in c):.3f} | {rmse.mean():.1f} / {rmse.max():.1f} |')
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
