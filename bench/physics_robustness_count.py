"""How often each controller winds the physics band under a disturbance, counted over seeds
(issue 16 and 11: near the plunge's cliff one run does not rank the controllers).

  python bench/physics_robustness_count.py --model M [--seeds 5] [--only TEXT] [--workers 2]
      [--set settle_ticks=400]

The main job's physics baseline conditions (``job.baselines.PHYSICS_CONDITIONS``, through the
same ``compare``: core closed loop, physics band of config/plunge.yaml,
config/planner_physics.yaml, 20 s from demo_00's start), each run ``--seeds`` times with 1 mrad
of joint-state noise added (seeds 0 to N - 1; the condition's own noise, where it has some,
is kept and only its seed changes). Prints per condition and controller how many runs ended
with the intended winding count, and the median hand-distance RMSE.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

NOISE_RAD = 0.001


def _run(job):
    model_path, condition, seed, changes = job
    from klwind_ros.core.band.scene import scene_from_dict
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.data import bagio
    from klwind_ros.data.profiles import world_profile
    from klwind_ros.data.training_data import demo_tracks
    from klwind_ros.job.baselines import compare


    from klwind_ros.data.training import profile_model
    profile = world_profile('physics')
    bags = sorted(Path(REPO / 'bags' / 'physics').glob('demo_*'))
    model, physics = profile_model(profile, Path(model_path)), profile.physics()
    demos = demo_tracks(bags, float(model.header['rate_hz']),
                        scene_from_dict(model.header['scene']))
    start = bagio.read_joint_states(bags[0], RIGHT_ARM).position[0]
    d = condition.disturbance
    noisy = dataclasses.replace(condition, disturbance=dataclasses.replace(
        d, noise_rad=d.noise_rad or NOISE_RAD, noise_seed=seed))
    row = compare(model, demos, start, (noisy,), seconds=20.0, world='physics',
                  physics=physics,
                  settings={**world_profile('physics').planner_settings(), **changes},
                  workers=1)[0]     # this bench's own pool shares the runs
    return condition.name, seed, row.results, row.events


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--model', type=Path, required=True,
                   help='a model of the physics demonstrations (trainer defaults on '
                   'bags/physics)')
    p.add_argument('--seeds', type=int, default=5)
    p.add_argument('--only', metavar='TEXT', help='only the conditions whose name has TEXT')
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--set', nargs='+', default=[], metavar='NAME=VALUE',
                   help='planner settings changed from config/planner_physics.yaml\'s')
    args = p.parse_args(argv)
    from klwind_ros.data.cli import parse_settings
    changes = parse_settings(args.set)
    from klwind_ros.job.baselines import KINDS, PHYSICS_CONDITIONS
    conditions = [c for c in PHYSICS_CONDITIONS if not args.only or args.only in c.name]
    jobs = [(str(args.model), c, seed, changes) for c in conditions
            for seed in range(args.seeds)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_run, jobs))
    print(f'{args.seeds} seeds of {NOISE_RAD * 1e3:.0f} mrad joint-state noise per condition'
          f'{", settings " + " ".join(args.set) if args.set else ""}; runs with the intended '
          'count (median RMSE, cm)\n')
    print('| condition | case | ' + ' | '.join(KINDS) + ' |')
    print('|' + '---|' * (2 + len(KINDS)))
    for c in conditions:
        rows = [r for name, _, r, _ in results if name == c.name]
        cells = []
        for kind in KINDS:
            wound = sum(r[kind][0] == c.windings for r in rows)
            rmse = float(np.median([r[kind][2] for r in rows]))
            cells.append(f'{wound} of {len(rows)} ({100 * rmse:.1f})')
        print(f'| {c.name} | {c.windings}:{c.hand_ref_m:.2f} | ' + ' | '.join(cells) + ' |',
              flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
