"""A cross-entropy search for the valve and second plunge at a converged band resolution (issue
29, deliver 2: the second winding is a 48-node artefact; docs/physics_world.md, "Convergence").

  .venv/bin/python bench/studies/physics_second_search.py [--res 80@0.5 ...] [--iterations 8]
      [--population 12] [--seed 0] [--w2cap RAD] [--start FIND.json] [--workers 2]
      [--out out/second_search.jsonl]

Each rollout is config/plunge.yaml's first plunge, then a candidate valve and second plunge
(their ranges in PARAMS, around the shipped ones), run from scratch at each ``--res`` by
:func:`klwind_ros.teach.search.run_sequence`, the population over ``--workers`` processes. The
search starts from the shipped settings, or from ``--start`` (a rollout's ``values``); with
``--w2cap`` the wrist roll is held below that angle, the corner smoothed (as
physics_sequences.py's ``w2cap``: the same motion away from the IK's clamp). The
score is minus the distance of the GLI's rise from two windings' (RISE), less 1 for an event
other than slip, the worst over the resolutions (so that a find is not a plateau of one band
resolution only). Every rollout goes to --out as a JSON line; one line per iteration is printed.
A study tool: verify a find at the finer resolutions with physics_sequences.py.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from klwind_ros.teach.search import cem_refit, logged, run_sequence  # noqa: E402

#: (step, setting, low, high, shipped)
PARAMS = (('valve', 'spin_deg', 20.0, 80.0, 52.0),
          ('second', 'roll_at_deg', 220.0, 280.0, 250.0),
          ('second', 'roll_deg', 150.0, 210.0, 175.0),
          ('second', 'roll2_deg', -110.0, -40.0, -75.0),
          ('second', 'hand_m', 0.24, 0.34, 0.28),
          ('second', 'push_m', 0.0, 0.08, 0.05),
          ('second', 'lean_deg', -15.0, 15.0, 0.0))
#: two windings' rise of the GLI (a band started wound twice, 80 to 128 nodes: about 1.9)
RISE = 1.93


def case_of(x, res: str, w2cap: float | None = None) -> dict:
    v = {(step, name): lo + (c + 1) * 0.5 * (hi - lo)
         for (step, name, lo, hi, _), c in zip(PARAMS, np.clip(x, -1, 1))}
    valve = {n: float(val) for (s, n), val in v.items() if s == 'valve'}
    second = {n: float(val) for (s, n), val in v.items() if s == 'second'}
    case = {'res': res, 'steps': [['plunge', {}], ['valve', valve], ['plunge', second]],
            'values': {'valve': valve, 'second': second}}
    if w2cap is not None:
        case['w2cap'] = w2cap
    return case


def coded(values: dict) -> np.ndarray:
    """A rollout's ``values`` in the search's [-1, 1] coding."""
    return np.array([2 * (values[step][name] - lo) / (hi - lo) - 1
                     for step, name, lo, hi, _ in PARAMS])


def score(row: dict) -> tuple[float, float]:
    steps = row['steps']
    end = steps[-1][1] if isinstance(steps[-1][1], float) else 0.0
    bad = set(row['events']) - {'slip'}
    return -abs(end - steps[0][1] - RISE) - float(bool(bad)), end


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--res', nargs='+', default=['80@0.5'])
    p.add_argument('--iterations', type=int, default=8)
    p.add_argument('--population', type=int, default=12)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--w2cap', type=float)
    p.add_argument('--start', type=Path)
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--out', type=Path, default=Path('out') / 'second_search.jsonl')
    args = p.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    mean = np.array([2 * (s - lo) / (hi - lo) - 1 for _, _, lo, hi, s in PARAMS])
    if args.start:
        mean = coded(json.loads(args.start.read_text()))
    std = np.full(len(PARAMS), 0.5 if not args.start else 0.2)
    best, t0 = None, time.monotonic()
    with args.out.open('a') as log, ProcessPoolExecutor(
            args.workers, mp_context=get_context('spawn')) as pool:
        for it in range(args.iterations):
            pop = np.clip(mean + std * rng.standard_normal((args.population, len(PARAMS))),
                          -1, 1)
            if it == 0:
                pop[0] = mean                       # where the search starts
            cases = [case_of(x, res, args.w2cap) for x in pop for res in args.res]
            rows = list(pool.map(run_sequence, cases))
            scores = []
            for i, x in enumerate(pop):
                mine = rows[i * len(args.res):(i + 1) * len(args.res)]
                graded = [score(row) for row in mine]
                sc, end = min(graded)
                scores.append(sc)
                line = {'iteration': it, 'score': round(sc, 3), 'gli_end': end,
                        'gli_end_per_res': dict(zip(args.res, (e for _, e in graded))),
                        'values': cases[i * len(args.res)]['values'],
                        'events': sorted({e for row in mine for e in row['events']}),
                        'w2max': max(row['w2max'] for row in mine),
                        'steps': [row['steps'] for row in mine]}
                best = logged(log, line, best)
            mean, std = cem_refit(pop, scores, mean, std)
            print(f'iteration {it + 1}: best {max(scores):.3f}, overall {best["score"]:.3f} '
                  f'(GLI {best["gli_end"]:.3f}) {best["values"]}, '
                  f'{time.monotonic() - t0:.0f} s', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
