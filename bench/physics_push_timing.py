"""When the push lands: the physics push row with the push moved in time (issue 16).

  python bench/physics_push_timing.py --model M [--at 3.5 3.6 ...] [--controllers kl]
      [--set NAME=VALUE ...] [--workers 2]

The main job's push row (``job.baselines``' 'pushed at 4 s': s0 +0.15, e1 -0.10 rad, one
winding at 0.35 m, the physics band of config/plunge.yaml, config/planner_physics.yaml, 20 s
from demo_00's start), in the core closed loop, with the push at each time of ``--at`` (s
after the first command) instead of 4 s. Over DDS the push lands a few ticks earlier or later
from run to run (the mock counts from the first command it receives, and the planner's ticks
are paced by the clock): if the outcome flips within that spread, the DDS row is a coin toss
that no single core run shows. Prints, per push time and controller: windings reached, final
GLI, hand-distance RMSE and the physics events.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--model', type=Path, required=True,
                   help='a model of the physics demonstrations (trainer defaults on '
                   'bags/physics)')
    p.add_argument('--at', type=float, nargs='+',
                   default=[float(t) for t in np.round(np.arange(3.5, 4.51, 0.1), 2)],
                   help='push times, s after the first command (default 3.5 to 4.5 every 0.1)')
    p.add_argument('--controllers', nargs='+', default=['kl'],
                   help='kl, replay, replay-closed-loop')
    p.add_argument('--duration-s', type=float, default=0.0,
                   help='the push over this long, s (Disturbance.push_duration_s; 0: a jump)')
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--set', nargs='+', default=[], metavar='NAME=VALUE',
                   help='planner settings changed from config/planner_physics.yaml\'s')
    args = p.parse_args(argv)
    from klwind_ros.core.band.scene import scene_from_dict
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.data import bagio
    from klwind_ros.data.profiles import world_profile
    from klwind_ros.data.training_data import demo_tracks
    from klwind_ros.job.baselines import KINDS, PHYSICS_CONDITIONS, compare


    from klwind_ros.data.training import profile_model
    from klwind_ros.data.cli import parse_settings
    bad = [k for k in args.controllers if k not in KINDS]
    if bad:
        print(f'error: --controllers: {bad} not in {list(KINDS)}', file=sys.stderr)
        return 2
    if any(not 0.0 < t < 20.0 for t in args.at):
        print(f'error: --at: {args.at}: push times must be in (0, 20) s', file=sys.stderr)
        return 2
    changes = parse_settings(args.set)
    pushed = next(c for c in PHYSICS_CONDITIONS if c.name.startswith('pushed'))
    conditions = tuple(dataclasses.replace(
        pushed, name=f'pushed at {t:.2f} s',
        disturbance=dataclasses.replace(pushed.disturbance, push_at_s=float(t),
                                        push_duration_s=args.duration_s))
        for t in args.at)
    profile = world_profile('physics')
    bags = sorted(Path(REPO / 'bags' / 'physics').glob('demo_*'))
    model, physics = profile_model(profile, args.model), profile.physics()
    demos = demo_tracks(bags, float(model.header['rate_hz']),
                        scene_from_dict(model.header['scene']))
    start = bagio.read_joint_states(bags[0], RIGHT_ARM).position[0]
    rows = compare(model, demos, start, conditions, 20.0, world='physics', physics=physics,
                   settings={**world_profile('physics').planner_settings(), **changes},
                   workers=args.workers, kinds=tuple(args.controllers),
                   progress=lambda r: print(f'  {r.condition}: ' + ', '.join(
                       f'{k} {v[0]} windings' for k, v in r.results.items()), flush=True))
    print(f'\n{pushed.name} (s0 +0.15, e1 -0.10 rad, over {args.duration_s:g} s), moved in '
          f'time; 1:{pushed.hand_ref_m:.2f}'
          f'{", settings " + " ".join(args.set) if args.set else ""}\n')
    print('| push at (s) | ' + ' | '.join(f'{k}: windings, abs(w_T - w_ref), RMSE (cm), events'
                                          for k in args.controllers) + ' |')
    print('|' + '---|' * (1 + len(args.controllers)))
    for t, r in zip(args.at, rows):
        cells = [f'{r.results[k][0]}, {r.results[k][1]:.3f}, {100 * r.results[k][2]:.1f}, '
                 + (', '.join(r.events[k]) or 'none') for k in args.controllers]
        print(f'| {t:.2f} | ' + ' | '.join(cells) + ' |')
    wound = [t for t, r in zip(args.at, rows) if r.results[args.controllers[0]][0] >= 1]
    print(f'\n{args.controllers[0]} winds with the push at {len(wound)} of {len(args.at)} times')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
