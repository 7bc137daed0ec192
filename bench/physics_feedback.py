"""GLI feedback on and off against the physics band (issue 16, deliver 4).

  python bench/physics_feedback.py [--bags bags/physics] [--model M] [--H-ref 0.35]
      [--only TEXT] [--noise-seeds N] [--seconds 25] [--restart-s 1] [--set NAME=VALUE ...]
      [--tug-at 9 12]

The planner on a model of the physics demonstrations (trained here with the trainer's
defaults unless --model), config/planner_physics.yaml's settings, one winding, in the core
closed loop against the physics band of config/plunge.yaml, from the first demonstration's
start (``--seconds``, default 25), with the planner's GLI feedback on, on
with the restart (``gli_restart_s``), and off, under conditions meant to
make the band slip or be wound already: a push mid-plunge (at 6 and at 9 s), a lower friction
(0.5 and 0.15 instead of 0.8), the wrist roll turned back or on by 1 rad mid-roll or once
wound, the band already wound once at the start, and the band's outer turn tugged off over
the object's head once wound (core.band.physics.BandTug: 15 N over 0.5 s at 9 or 12 s; the
one condition here that unwinds the band). Prints a markdown table:
the physics band's GLI at the start, its largest, at the end, the windings it stands for, and
the planner's restarts.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

PUSH_RAD = (0.15, 0.0, 0.0, -0.10, 0.0, 0.0, 0.0)
# the last wrist joint (the object's roll about its own axis) turned back: the roll winds
WRIST_BACK_RAD = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[1])
    p.add_argument('--bags', type=Path, default=REPO / 'bags' / 'physics')
    p.add_argument('--model', type=Path, help='a trained model (default: train one here)')
    p.add_argument('--H-ref', dest='h_ref', type=float, default=0.35)
    p.add_argument('--only', metavar='TEXT', help='only the conditions whose name has TEXT')
    p.add_argument('--noise-seeds', type=int, default=0, metavar='N',
                   help='run each condition N more times with 1 mrad joint-state noise (seeds '
                   '0 to N - 1): is an on/off difference the feedback, or chaos?')
    p.add_argument('--seconds', type=float, default=25.0)
    p.add_argument('--restart-s', type=float, default=1.0, help='gli_restart_s of the second '
                   'row per condition (feedback on, and the policy started again when the '
                   'band\'s windings differ from the belief\'s this long; the first row: '
                   'feedback on without it)')
    p.add_argument('--set', nargs='+', default=[], metavar='NAME=VALUE',
                   help='planner settings beside config/planner_physics.yaml\'s')
    p.add_argument('--tug-at', nargs='+', type=float, default=[9.0, 12.0], metavar='S',
                   help='the tug rows: the outer turn tugged off at these times, s (default 9 '
                   'and 12)')
    args = p.parse_args(argv)

    from klwind_ros.core.band.physics import BandTug
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.robot.arm import Disturbance
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.core.simulation import run_model
    from klwind_ros.data import bagio
    from klwind_ros.data.profiles import world_profile


    from klwind_ros.data.training import profile_model
    from klwind_ros.data.cli import parse_settings
    profile = world_profile('physics')
    bags = sorted(Path(args.bags).glob('demo_*'))
    model, physics = profile_model(profile, args.model), profile.physics()
    start = bagio.read_joint_states(bags[0], RIGHT_ARM).position[0]
    settings = {**world_profile('physics').planner_settings(), **parse_settings(args.set)}
    conditions = {
        'pushed at 6 s (mid-plunge)': (Disturbance(push_at_s=6.0, push_rad=PUSH_RAD), physics,
                                       'hooked'),
        **{f'outer turn tugged off at {at:g} s (15 N, 0.5 s)': (
            Disturbance(), physics, 'hooked', BandTug(at_s=at)) for at in args.tug_at},
        'pushed at 9 s': (Disturbance(push_at_s=9.0, push_rad=PUSH_RAD), physics, 'hooked'),
        'friction 0.5': (Disturbance(), dataclasses.replace(physics, friction=0.5), 'hooked'),
        'band already wound once': (Disturbance(), physics, 'wound1'),
        'friction 0.15': (Disturbance(), dataclasses.replace(physics, friction=0.15), 'hooked'),
        'wrist rolled back 1 rad at 5 s (mid-roll)': (
            Disturbance(push_at_s=5.0, push_rad=WRIST_BACK_RAD), physics, 'hooked'),
        'wrist rolled back 1 rad at 12 s (wound)': (
            Disturbance(push_at_s=12.0, push_rad=WRIST_BACK_RAD), physics, 'hooked'),
        'wrist rolled on 1 rad at 4 s (mid-roll)': (
            Disturbance(push_at_s=4.0, push_rad=tuple(-x for x in WRIST_BACK_RAD)), physics,
            'hooked'),
    }
    conditions = {k: v for k, v in conditions.items() if not args.only or args.only in k}
    print(f'levels hooked {model.levels["hooked"]:.2f}, one winding '
          f'{model.levels["single"]:.2f}; one winding wanted, H_ref {args.h_ref} m\n')
    print('| condition | GLI feedback | GLI start | GLI largest | GLI end | windings | '
          'restarts | events |')
    print('|---|---|---|---|---|---|---|---|')
    runs = [(name, seed) for name in conditions for seed in [None, *range(args.noise_seeds)]]
    for name, seed in runs:
        disturbance, world_physics, band_start, *tug = conditions[name]
        if seed is not None:
            disturbance = dataclasses.replace(disturbance, noise_rad=0.001, noise_seed=seed)
            name = f'{name}, 1 mrad noise seed {seed}'
        modes = (('on', {'gli_feedback': True, 'gli_restart_s': 0.0}),
                 (f'on, restart after {args.restart_s:g} s',
                  {'gli_feedback': True, 'gli_restart_s': args.restart_s}),
                 ('off', {'gli_feedback': False}))
        for label, mode in modes:
            config = dataclasses.replace(PlannerConfig(), windings=1, H_ref=args.h_ref,
                                         **{**settings, **mode})
            run, ctrl = run_model(model, config, args.seconds, 'physics', disturbance,
                                  start_right=start, physics=world_physics,
                                  band_start=band_start, tug=tug[0] if tug else None)
            events = ', '.join(sorted({e for _, e in run.events})) or 'none'
            print(f'| {name} | {label} | {run.gli[0]:.2f} | {np.max(run.gli):.2f} | '
                  f'{run.gli[-1]:.2f} | {run.windings(model.levels)} | {ctrl.restarts_} | '
                  f'{events} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
