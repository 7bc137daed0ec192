"""The first plunge's settings as smooth functions of the hand distance H (issue 29, deliver 2):
fitted to the converged finds of ``physics_hand_search.py``, run across the range.

  .venv/bin/python bench/studies/physics_hand_function.py [--family linear|flat]
      [--hands 0.20 0.225 ... 0.45] [--res 80@0.5 ...] [--noise 0.02 --seeds 10 [--seed0 K]]
      [--scan SETTING OFFSET ...] [--turns 2 | --retimed] [--workers 2] [--out FILE.jsonl]

The finds (``by_hand:`` in config/plunge.yaml: the searches' best plunge within 2 cm of its home
at 0.20, 0.25, 0.35 and 0.40 m, each converged at 80 nodes / 0.5 ms and two finer resolutions;
docs/physics_world.md, "Winding at another hand distance") are points; a family turns them into
a function of H:

- ``linear``: every setting a least-squares line in H through the finds (the product's
  :class:`~klwind_ros.teach.plunge.PlungeByHand`);
- ``flat``: the plunge's height above the fork and its lean lines in H (both move with H in the
  finds), the roll, roll position, push and roll back their medians (they scatter without
  trend; the 0.25-m find's roll position and roll back are its own).

For each H and resolution the plunge runs once from the home at H (nominal), as
``physics_sequences.py`` runs a case; with ``--noise F --seeds N``, N times instead, each
setting drawn as the teacher draws it (times 1 + F x a standard normal; seed k's draws from
``numpy.random.default_rng(k)``, the same at every H and resolution). ``--scan roll2_deg -10 0
10`` runs the lines with that setting moved by each offset at every H instead (a plateau's
width, to put the lines in its middle). Prints one line per run
(GLI at the start and end, the strict test: a rise within 0.15 of 0.96, or 1.93 with two, the hand
distance's range over the run, the events) and a table at the end. A study tool: a function
that holds becomes the teacher's.

``--turns 2`` runs the whole manoeuvre at H instead (config/plunge.yaml's, as
:class:`~klwind_ros.teach.plunge.WindingByHand` has it: the first plunge on its lines, the valve,
the second plunge on its lines, retimed to the acceleration limit, the wrist roll capped), the
noise on every setting of every step (seed k's draws in the steps' order, the first plunge's
the same as with one turn), judged by two windings' rise (TWO_RISE). ``--retimed``: one turn, as
the manoeuvre at H runs it (its paths retimed to the acceleration limit).
"""
from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from klwind_ros.teach.plunge import (  # noqa: E402
    PlungeByHand,
    load_plunge_by_hand,
    load_winding_by_hand,
)
from klwind_ros.teach.search import run_sequence  # noqa: E402

#: the settings that move with H in the finds (the ``flat`` family fits lines to these only)
TRENDED = ('hand_m', 'lean_deg')
#: a winding's rise, and the strict count's tolerance (teach/convergence.py)
ONE_RISE, TOLERANCE = 0.96, 0.15
#: two windings' rise (a band started wound twice, 80 to 128 nodes: physics_second_search.py)
TWO_RISE = 1.93


def settings_at(family: str, by_hand: PlungeByHand, hand_m: float) -> dict[str, float]:
    """The fitted settings at ``hand_m`` (the product's lines for ``linear``; beyond the finds'
    span too: the study measures where they stop winding)."""
    plunge = by_hand.at(hand_m, extrapolate=True)
    out = {n: getattr(plunge, n) for n in by_hand.FITTED}
    if family == 'flat':
        for n in set(by_hand.FITTED) - set(TRENDED):
            out[n] = float(np.median([v[n] for _, v in by_hand.finds]))
    return out


def shifted(settings: dict[str, float], offset: dict[str, float]) -> dict[str, float]:
    return {n: v + offset.get(n, 0.0) for n, v in settings.items()}


def noisy(settings: dict[str, float], noise: float, seed: int | None) -> dict[str, float]:
    if seed is None:
        return settings
    draws = np.random.default_rng(seed).standard_normal(len(settings))
    return {n: v * (1.0 + noise * d) for (n, v), d in zip(settings.items(), draws)}


def noisy_steps(steps: list, noise: float, seed: int | None) -> list:
    """Every step's settings off by ``noise`` (relative) as :func:`noisy` draws them, one
    stream of draws for all steps in order."""
    if seed is None:
        return steps
    sizes = [len(over) for _, over in steps]
    draws = np.random.default_rng(seed).standard_normal(sum(sizes))
    out, k = [], 0
    for (kind, over), n in zip(steps, sizes):
        out.append([kind, {name: v * (1.0 + noise * d)
                           for (name, v), d in zip(over.items(), draws[k:k + n])}])
        k += n
    return out


def verdict(row: dict, hand_m: float, seed: int | None = None, rise: float = ONE_RISE
            ) -> dict:
    steps = row['steps']
    start = steps[0][1]
    end = steps[-1][1] if isinstance(steps[-1][1], float) else float('nan')
    lo, hi = row['hand_m']
    bad = sorted(set(row['events']) - {'slip'})
    return {'hand_m': hand_m, 'res': row['res'], 'seed': seed, 'gli_start': start,
            'gli_end': end,
            'wound': bool(abs(end - start - rise) <= TOLERANCE and not bad),
            'hand_range_m': [lo, hi], 'off_m': round(max(hand_m - lo, hi - hand_m), 4),
            'events': row['events'], 'w2max': row['w2max'],
            'peak_accel_rad_s2': row['peak_accel_rad_s2'],
            'limit_margin_rad': row['limit_margin_rad'], 'wall_s': row['wall_s']}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--family', choices=('linear', 'flat'), default='linear')
    p.add_argument('--hands', type=float, nargs='+',
                   default=[round(0.20 + 0.025 * i, 3) for i in range(11)])
    p.add_argument('--res', nargs='+', default=['80@0.5'])
    p.add_argument('--noise', type=float, default=0.02,
                   help='relative noise on each setting with --seeds (default %(default)s)')
    p.add_argument('--seeds', type=int, default=0, help='noisy runs per H and resolution')
    p.add_argument('--seed0', type=int, default=0, help='the first seed (default 0)')
    p.add_argument('--scan', nargs='+', metavar=('SETTING', 'OFFSET'),
                   help='a fitted setting and offsets to add to it, each a column')
    p.add_argument('--turns', type=int, choices=(1, 2), default=1,
                   help='2: the whole manoeuvre at H (config/plunge.yaml), twice wound')
    p.add_argument('--retimed', action='store_true',
                   help='one turn: the paths retimed to motion: accel_limit_rad_s2 (and the '
                   'wrist cap), as the manoeuvre at H runs them (always so with --turns 2)')
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--out', type=Path)
    args = p.parse_args(argv)
    seeds = list(range(args.seed0, args.seed0 + args.seeds)) or [None]
    if args.scan:
        if args.scan[0] not in PlungeByHand.FITTED or len(args.scan) < 2:
            p.error(f'--scan: one of {", ".join(PlungeByHand.FITTED)} and offsets')
        name, offsets = args.scan[0], [float(v) for v in args.scan[1:]]
        columns = [(f'{name} {o:+g}', {name: o}) for o in offsets]
    else:
        columns = [(res, {}) for res in args.res]
    by_hand = load_plunge_by_hand(REPO / 'config' / 'plunge.yaml')
    print(json.dumps({'family': args.family, 'lines (slope per m, at 0)': {
        n: c.round(4).tolist() for n, c in by_hand.lines().items()}}))
    res0 = args.res[0]
    cases = [{'name': f'H{h:.3f} seed {k}', 'res': res0 if args.scan else label, 'home_m': h,
              'seed': k, 'column': label, 'steps': [['plunge', noisy(shifted(
                  settings_at(args.family, by_hand, h), offset), args.noise, k)]]}
             for label, offset in columns for h in args.hands for k in seeds]
    rise = ONE_RISE
    winding = load_winding_by_hand(REPO / 'config' / 'plunge.yaml')
    if args.retimed:
        for case in cases:
            case.update(w2cap=winding.w2_cap_rad, accel_limit=winding.accel_limit_rad_s2)
    if args.turns == 2:
        cases = [dict(case, **winding.case(case['home_m'], 2, case['res'], extrapolate=True))
                 for case in cases]
        for case in cases:
            case['steps'] = noisy_steps(case['steps'], args.noise, case['seed'])
        rise = TWO_RISE
    rows = []
    with ProcessPoolExecutor(args.workers, mp_context=get_context('spawn')) as pool:
        for case, row in zip(cases, pool.map(run_sequence, cases)):
            rows.append(dict(verdict(row, case['home_m'], case['seed'], rise),
                             column=case['column']))
            print(json.dumps(rows[-1]), flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(''.join(json.dumps(r) + '\n' for r in rows))
    labels = [label for label, _ in columns]
    print('\n| H (m) | ' + ' | '.join(labels) + ' |')
    print('|---|' + '---|' * len(labels))
    for h in args.hands:
        cells = []
        for label in labels:
            mine = [r for r in rows if r['hand_m'] == h and r['column'] == label]
            if len(mine) > 1:
                wound = [r for r in mine if r['wound']]
                misses = ', '.join(f"{r['seed']}: {r['gli_end']:.2f}" for r in mine
                                   if not r['wound'])
                cells.append(f"{len(wound)} of {len(mine)}, off at most "
                             f"{max(r['off_m'] for r in mine) * 100:.1f} cm"
                             + (f' (misses {misses})' if misses else ''))
                continue
            r = mine[0]
            extra = ','.join(e for e in r['events'] if e != 'slip')
            cells.append(f"{r['gli_end']:.2f} ({args.turns if r['wound'] else 'no'}), "
                         f"{r['off_m'] * 100:.1f} cm{' ' + extra if extra else ''}")
        print(f'| {h:.3f} | ' + ' | '.join(cells) + ' |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
