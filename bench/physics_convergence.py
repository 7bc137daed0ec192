"""Does a physics winding survive a finer band? The manoeuvre at several resolutions (issue 29).

  .venv/bin/python bench/physics_convergence.py [--turns 1 2] [--hand-m 0.25 0.40]
      [--resolutions 48@1 80@0.5 96@0.5 128@0.25] [--start hooked] [--set band_ea_n=3.5 ...]
      [--workers 2] [--json out/convergence.json]

The physics teacher's manoeuvre (config/plunge.yaml: the plunge, and for two windings the
valve and the second plunge; then the move to the demonstration's hand distance and a hold),
nominal (no start or parameter noise), with the band simulated at each resolution
(``NODES@TIMESTEP_MS``) and nothing else changed. A result counts as converged only if it holds
at the chosen resolution and at two finer ones. Per row: the GLI at the plateau after the
first winding (its median over the last second before the valve, or the end for one winding),
the GLI at the end (median of the last 0.2 s), the winding count read from it by the planner's
own rule (``windings_at``, levels of config/plunge.yaml's world), the largest band edge
strain over the run (edge length over its rest length, less 1), the physics events, and the
real-time factor. ``--start wound1``: the band started wound once (a helix on the hand's
side of the collar) instead of hooked; the count is then the windings the manoeuvre added.
Rows run in ``--workers`` processes.
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from klwind_ros.teach.convergence import (Resolution, measured_levels,  # noqa: E402
                                                   run_manoeuvre)


@functools.lru_cache(maxsize=1)
def _setup() -> tuple:
    """Kinematics, scene, config/plunge.yaml's physics and manoeuvre, the left arm's joints
    and the plunge's home (7,)."""
    from klwind_ros.core.band.scene import load_scene
    from klwind_ros.core.robot.kinematics import BaxterKinematics
    from klwind_ros.teach.plunge import load_winding
    from klwind_ros.teach.plunge_teacher import home_pose
    from klwind_ros.files import config_path, load_poses
    kin = BaxterKinematics()
    physics, winding = load_winding(config_path('plunge.yaml'), config_path('scene.yaml'))
    poses = load_poses()
    left = np.asarray(poses['left_hold'], dtype=float)
    home = home_pose(kin, left, np.asarray(poses['start_right'], dtype=float))
    return kin, load_scene(config_path('scene.yaml')), physics, winding, left, home


@functools.lru_cache(maxsize=None)
def _levels(resolution: Resolution, overrides: tuple) -> list[float]:
    kin, geom, physics, _, left, home = _setup()
    physics = dataclasses.replace(resolution.apply(physics), **dict(overrides))
    return measured_levels(geom, physics, left, home, kin)


def _row(args) -> dict:
    turns, hand_m, resolution, overrides, start = args
    kin, geom, physics, winding, left, home = _setup()
    physics = dataclasses.replace(physics, **dict(overrides))
    try:
        return run_manoeuvre(turns, hand_m, resolution, geom, physics, winding, left, home,
                             _levels(resolution, overrides), kin, start).as_dict()
    except RuntimeError as exc:     # PhysicsDiverged: a result of the row, not of the bench
        return {'turns': turns, 'hand_m': hand_m, 'resolution': resolution.label,
                'diverged': str(exc)}


def _count(count) -> str:
    return 'between levels' if count is None else str(count)


def _value(text: str):
    try:
        return float(text)
    except ValueError:
        return text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--turns', type=int, nargs='+', choices=(1, 2), default=[1, 2])
    p.add_argument('--hand-m', type=float, nargs='+', default=[0.25, 0.40],
                   help='final hand distances, m (the move after the winding)')
    p.add_argument('--resolutions', type=Resolution.parse, nargs='+',
                   default=[Resolution.parse(r) for r in ('48@1', '80@0.5', '96@0.5',
                                                          '128@0.25')],
                   help='band nodes @ time step in ms')
    p.add_argument('--start', choices=('hooked', 'wound1', 'wound2'), default='hooked',
                   help='how the band starts')
    p.add_argument('--set', nargs='+', default=[], metavar='NAME=VALUE',
                   help='physics settings beside config/plunge.yaml\'s, e.g. band_ea_n=3.5')
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--json', type=Path, help='write the rows here too')
    args = p.parse_args(argv)
    overrides = {}
    for item in args.set:
        name, sep, value = item.partition('=')
        if not sep:
            p.error(f'--set {item!r}: expected NAME=VALUE')
        overrides[name] = _value(value)
    frozen = tuple(sorted(overrides.items()))
    jobs = [(t, h, r, frozen, args.start) for t in args.turns for h in args.hand_m
            for r in args.resolutions]
    physics = overrides or 'as in config/plunge.yaml'
    print(f'{len(jobs)} rollouts on {args.workers} workers; band started {args.start}; '
          f'physics {physics}', flush=True)
    print('| turns | hand (m) | nodes @ step | GLI after winding 1 | GLI at end | count | '
          'largest edge strain | events | teacher\'s screening | real-time factor |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    rows = []
    t0 = time.monotonic()
    with ProcessPoolExecutor(args.workers, mp_context=get_context('spawn')) as pool:
        for row in pool.map(_row, jobs):
            rows.append(row)
            if 'diverged' in row:
                print(f'| {row["turns"]} | {row["hand_m"]:.2f} | {row["resolution"]} | '
                      f'diverged: {row["diverged"]} |||||', flush=True)
                continue
            print(f'| {row["turns"]} | {row["hand_m"]:.2f} | {row["resolution"]} | '
                  f'{row["gli_first"]:.2f} | {row["gli_end"]:.2f} | {_count(row["count"])} | '
                  f'{row["max_strain"]:.2f} | {", ".join(row["events"]) or "none"} | '
                  f'{"; ".join(row["problems"]) or "passes"} | '
                  f'{row["realtime_factor"]:.2f} |', flush=True)
    print(f'\n{time.monotonic() - t0:.0f} s')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({'overrides': overrides, 'rows': rows}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
