"""A cross-entropy search for the valve and second plunge at a converged band resolution (issue
29, deliver 2: the second winding is a 48-node artefact; docs/physics_world.md, "Convergence").

  .venv/bin/python bench/studies/physics_second_search.py [--res 80@0.5 ...] [--iterations 8]
      [--population 12] [--seed 0] [--w2cap RAD] [--start FIND.json] [--workers 2]
      [--home H [--accel-limit 10]] [--out out/second_search.jsonl]

Each rollout is config/plunge.yaml's first plunge, then a candidate valve and second plunge
(their ranges in PARAMS, around the shipped ones), run from scratch at each ``--res`` by
:func:`klwind_ros.teach.search.run_sequence`, the population over ``--workers`` processes. The
search starts from the shipped settings, or from ``--start`` (a rollout's ``values``); with
``--w2cap`` the wrist roll is held below that angle, the corner smoothed (as
physics_sequences.py's ``w2cap``: the same motion away from the IK's clamp). The
score is minus the distance of the GLI's rise from two windings' (RISE), less 1 for an event
other than slip, the worst over the resolutions (so that a find is not a plateau of one band
resolution only). Every rollout goes to --out as a JSON line; one line per iteration is printed.

With ``--home H`` the search is of the second plunge at hand distance H: the home at H, the
first plunge on its lines in H (config/plunge.yaml ``by_hand:``) and the ``converged:`` valve
are run once per resolution and worker and each candidate branches from there (a deep copy of
the world: :class:`klwind_ros.teach.search.Sequence`); the second plunge's settings only are
searched (HOME_PARAMS, its hand height about H), ``--start`` from ``converged:``, and the score
loses 20 per m that the hand distance strays beyond 1.5 cm of H over the run (the target: within
2 cm); ``--accel-limit`` retimes every path to that joint acceleration (rad/s^2 over 50 ms).
A study tool: verify a find at the finer resolutions with physics_sequences.py.
"""
from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from klwind_ros.files import config_path  # noqa: E402
from klwind_ros.teach.plunge import load_converged_second, load_plunge_by_hand  # noqa: E402
from klwind_ros.teach.search import (  # noqa: E402
    Sequence,
    cem_refit,
    logged,
    run_sequence,
    run_steps,
)

#: (step, setting, low, high, shipped)
PARAMS = (('valve', 'spin_deg', 20.0, 80.0, 52.0),
          ('second', 'roll_at_deg', 220.0, 280.0, 250.0),
          ('second', 'roll_deg', 150.0, 210.0, 175.0),
          ('second', 'roll2_deg', -110.0, -40.0, -75.0),
          ('second', 'hand_m', 0.24, 0.34, 0.28),
          ('second', 'push_m', 0.0, 0.08, 0.05),
          ('second', 'lean_deg', -15.0, 15.0, 0.0))
#: the second plunge at a hand distance H (--home): (setting, low, high) about H for hand_m
HOME_PARAMS = (('roll_at_deg', 220.0, 280.0), ('roll_deg', 150.0, 210.0),
               ('roll2_deg', -110.0, -40.0), ('hand_m', -0.04, 0.10), ('push_m', 0.0, 0.08),
               ('lean_deg', -15.0, 15.0))
#: the hand distance may stray this far from H before the score pays for it, m
HAND_SLACK_M = 0.015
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


def rollout_line(iteration: int, sc: float, end: float, values: dict, res: list, rows: list,
                 graded: list) -> dict:
    """A candidate's log line from its rows at the resolutions ``res`` and their scores."""
    return {'iteration': iteration, 'score': round(sc, 3), 'gli_end': end,
            'gli_end_per_res': dict(zip(res, (e for _, e in graded))), 'values': values,
            'events': sorted({e for row in rows for e in row['events']}),
            'w2max': max(row['w2max'] for row in rows), 'steps': [row['steps'] for row in rows]}


def report(iteration: int, scores, best: dict, t0: float, extra: str = '') -> None:
    print(f'iteration {iteration + 1}: best {max(scores):.3f}, overall {best["score"]:.3f} '
          f'(GLI {best["gli_end"]:.3f}{extra}) {best["values"]}, '
          f'{time.monotonic() - t0:.0f} s', flush=True)


def home_prefix(home_m: float, res: str, w2cap, accel_limit) -> dict:
    """The case that --home's candidates share: the first plunge on its lines, the valve."""
    by_hand = load_plunge_by_hand(config_path('plunge.yaml'))
    valve, _, _ = load_converged_second(config_path('plunge.yaml'))
    first = by_hand.at(home_m)
    return {'res': res, 'home_m': home_m, 'w2cap': w2cap, 'accel_limit': accel_limit,
            'steps': [['plunge', {n: getattr(first, n) for n in by_hand.FITTED}],
                      ['valve', {'spin_deg': valve.spin_deg}]]}


#: a worker's shared starts (:func:`branch`), by case
_PREFIXES: dict = {}


def branch(job: tuple[dict, dict]) -> dict:
    """A second plunge ``over`` run from the shared start ``prefix`` (run once a worker)."""
    prefix, over = job
    key = json.dumps(prefix, sort_keys=True)
    if key not in _PREFIXES:
        seq = Sequence(prefix)
        run_steps(seq, prefix['steps'])
        _PREFIXES[key] = seq
    return run_steps(copy.deepcopy(_PREFIXES[key]), [['plunge', over]])


def home_values(x, home_m: float) -> dict:
    values = {n: lo + (c + 1) * 0.5 * (hi - lo) for (n, lo, hi), c in
              zip(HOME_PARAMS, np.clip(x, -1, 1))}
    values['hand_m'] += home_m
    return {n: float(v) for n, v in values.items()}


def home_coded(values: dict, home_m: float) -> np.ndarray:
    shifted = dict(values, hand_m=values['hand_m'] - home_m)
    return np.clip([2 * (shifted[n] - lo) / (hi - lo) - 1 for n, lo, hi in HOME_PARAMS], -1, 1)


def home_score(row: dict, home_m: float) -> tuple[float, float]:
    """:func:`score`, less 20 per m of the hand's stray beyond HAND_SLACK_M of ``home_m``."""
    sc, end = score(row)
    lo, hi = row['hand_m']
    stray = max(home_m - lo, hi - home_m) - HAND_SLACK_M
    return sc - 20.0 * max(stray, 0.0), end


def search_at_home(args) -> int:
    """--home: the cross-entropy search of the second plunge at hand distance args.home."""
    rng = np.random.default_rng(args.seed)
    _, second, cap = load_converged_second(config_path('plunge.yaml'))
    w2cap = cap if args.w2cap is None else args.w2cap
    start = dict(second, hand_m=args.home + 0.04)
    if args.start:
        start = json.loads(args.start.read_text())['values']
    mean = home_coded(start, args.home)
    std = np.full(len(HOME_PARAMS), 0.3)
    prefixes = [home_prefix(args.home, res, w2cap, args.accel_limit) for res in args.res]
    best, t0 = None, time.monotonic()
    with args.out.open('a') as log, ProcessPoolExecutor(
            args.workers, mp_context=get_context('spawn')) as pool:
        for it in range(args.iterations):
            pop = np.clip(mean + std * rng.standard_normal((args.population, len(mean))), -1, 1)
            if it == 0:
                pop[0] = mean
            values = [home_values(x, args.home) for x in pop]
            rows = list(pool.map(branch, [(pre, v) for v in values for pre in prefixes]))
            scores = []
            for i, v in enumerate(values):
                mine = rows[i * len(prefixes):(i + 1) * len(prefixes)]
                graded = [home_score(row, args.home) for row in mine]
                sc, end = min(graded)
                scores.append(sc)
                line = dict(rollout_line(it, sc, end, v, args.res, mine, graded),
                            home_m=args.home,
                            hand_m=[min(r['hand_m'][0] for r in mine),
                                    max(r['hand_m'][1] for r in mine)],
                            peak_accel_rad_s2=max(r['peak_accel_rad_s2'] for r in mine))
                best = logged(log, line, best)
            mean, std = cem_refit(pop, scores, mean, std)
            report(it, scores, best, t0, f', hand {best["hand_m"]}')
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--res', nargs='+', default=['80@0.5'])
    p.add_argument('--iterations', type=int, default=8)
    p.add_argument('--population', type=int, default=12)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--w2cap', type=float)
    p.add_argument('--start', type=Path)
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--home', type=float, help='the second plunge at this hand distance, m')
    p.add_argument('--accel-limit', type=float, help='rad/s^2 over 50 ms (with --home)')
    p.add_argument('--out', type=Path, default=Path('out') / 'second_search.jsonl')
    args = p.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.home is not None:
        return search_at_home(args)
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
                line = rollout_line(it, sc, end, cases[i * len(args.res)]['values'], args.res,
                                    mine, graded)
                best = logged(log, line, best)
            mean, std = cem_refit(pop, scores, mean, std)
            report(it, scores, best, t0)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
