"""A cross-entropy search for a plunge that winds the physics band once from a home at hand
distance H (issue 29, deliver 2; 2026-12-24: docs/physics_world.md, "Convergence").

  .venv/bin/python bench/studies/physics_hand_search.py H [--res 80@0.5] [--iterations 6]
      [--population 12] [--seed 0] [--within-m 0.02] [--out out/hand_search_H.jsonl]

Varies the first plunge's roll, roll position, push, roll back, lean and hand height (their
ranges in PARAMS) from config/plunge.yaml's, one rollout per candidate on one core
(:func:`klwind_ros.teach.search.run_sequence`); the score is minus the distance of the GLI's
rise from one winding's (0.96), less 1 for an event other than slip, an IK error over 1 mm or
the wrist roll within 0.1 rad of its limit. Every rollout goes to --out as a JSON line; one
line per iteration is printed. A study tool: verify a find at other resolutions with
physics_sequences.py.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from klwind_ros.teach.search import cem_refit, logged, run_sequence  # noqa: E402

#: (plunge parameter, low, high)
PARAMS = (('roll_deg', 150.0, 230.0), ('roll_at_deg', 90.0, 210.0), ('push_m', 0.0, 0.10),
          ('roll2_deg', -130.0, -30.0), ('lean_deg', -20.0, 20.0), ('hand_m', 0.20, 0.45))


def values(x, params=PARAMS) -> dict:
    return {n: float(lo + (c + 1) * 0.5 * (hi - lo))
            for (n, lo, hi), c in zip(params, np.clip(x, -1, 1))}


def score(row: dict, hand_m: float, band_m: float | None) -> tuple[float, float]:
    """(score, GLI at the end) of one rollout; with ``band_m``, less the hand distance's
    excursion beyond ``band_m`` from ``hand_m`` over the run (in cm)."""
    steps = row['steps']
    last = steps[-1]
    end = last[1] if isinstance(last[1], float) else 0.0
    bad = set(row['events']) - {'slip'}
    ik_mm = last[3] if len(last) > 3 else 99.0
    out = (-abs(end - steps[0][1] - 0.96) - float(bool(bad)) - float(ik_mm > 1.0)
           - float(row['w2max'] > 2.95))
    if band_m is not None:
        lo, hi = row['hand_m']
        out -= 100.0 * max(hand_m - band_m - lo, hi - hand_m - band_m, 0.0)
    return out, end


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('hand_m', type=float)
    p.add_argument('--res', default='80@0.5')
    p.add_argument('--iterations', type=int, default=6)
    p.add_argument('--population', type=int, default=12)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--out', type=Path)
    p.add_argument('--plunge-hand-m', type=float, nargs=2, default=PARAMS[-1][1:],
                   metavar=('LO', 'HI'), help='the range of the plunge\'s hand height above the '
                   'fork, m (default %(default)s)')
    p.add_argument('--within-m', type=float, help='penalise a hand distance further than this '
                   'from H at any time of the run (issue 29: 0.02)')
    args = p.parse_args(argv)
    params = PARAMS[:-1] + (('hand_m', *args.plunge_hand_m),)
    out = args.out or Path('out') / f'hand_search_{args.hand_m:.2f}.jsonl'
    out.parent.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    nominal = {'roll_deg': 190.0, 'roll_at_deg': 147.0, 'push_m': 0.05, 'roll2_deg': -90.0,
               'lean_deg': 0.0, 'hand_m': args.hand_m}
    mean = np.clip([2 * (nominal[n] - lo) / (hi - lo) - 1 for n, lo, hi in params], -1, 1)
    std = np.full(len(params), 0.5)
    best, t0 = None, time.monotonic()
    with out.open('a') as log:
        for it in range(args.iterations):
            pop = np.clip(mean + std * rng.standard_normal((args.population, len(params))),
                          -1, 1)
            if it == 0:
                pop[0] = mean                      # config/plunge.yaml's, at this home
            scores = []
            for x in pop:
                v = values(x, params)
                row = run_sequence({'res': args.res, 'home_m': args.hand_m,
                                    'steps': [['plunge', v]]})
                sc, end = score(row, args.hand_m, args.within_m)
                scores.append(sc)
                line = {'iteration': it, 'score': round(sc, 3), 'values': v, 'gli_end': end,
                        'events': row['events'], 'w2max': row['w2max'],
                        'hand_range_m': row['hand_m'],
                        'where': row['steps'][-1][2] if len(row['steps'][-1]) > 2 else ''}
                best = logged(log, line, best)
            mean, std = cem_refit(pop, scores, mean, std)
            print(f'H {args.hand_m} iteration {it + 1}: best {max(scores):.3f}, overall '
                  f'{best["score"]:.3f} (GLI {best["gli_end"]:.3f}) {best["values"]}, '
                  f'{time.monotonic() - t0:.0f} s', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
