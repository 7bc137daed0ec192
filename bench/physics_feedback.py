"""GLI feedback on and off against the physics band (issue 16, deliver 4).

  python bench/physics_feedback.py [--bags bags/physics] [--model M] [--H-ref 0.35]
      [--only TEXT] [--noise-seeds N] [--set NAME=VALUE ...]

The planner on a model of the physics demonstrations (trained here with the trainer's
defaults unless --model), config/planner_physics.yaml's settings, one winding, in the core
closed loop against the physics band of config/plunge.yaml, 20 s from the first
demonstration's start, with the planner's GLI feedback on and off, under conditions meant to
make the band slip or be wound already: a push mid-plunge (at 6 and at 9 s), a lower friction
(0.5 and 0.15 instead of 0.8), the wrist roll turned back or on by 1 rad mid-roll or once
wound, and the band already wound once at the start. Prints a markdown table:
the physics band's GLI at the start, its largest, at the end, and the windings it stands for.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / 'bench'))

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
    p.add_argument('--set', nargs='+', default=[], metavar='NAME=VALUE',
                   help='planner settings beside config/planner_physics.yaml\'s')
    args = p.parse_args(argv)

    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.robot.arm import Disturbance
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.core.simulation import run_model
    from klwind_ros.data import bagio
    from klwind_ros.data.config import physics_planner_settings

    from physics_closed_loop import parse_set, physics_setup
    bags, model, physics = physics_setup(args.bags, args.model)
    start = bagio.read_joint_states(bags[0], RIGHT_ARM).position[0]
    settings = {**physics_planner_settings(), **parse_set(args.set)}
    conditions = {
        'pushed at 6 s (mid-plunge)': (Disturbance(push_at_s=6.0, push_rad=PUSH_RAD), physics,
                                       'hooked'),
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
    print('| condition | GLI feedback | GLI start | GLI largest | GLI end | windings | events |')
    print('|---|---|---|---|---|---|---|')
    runs = [(name, seed) for name in conditions for seed in [None, *range(args.noise_seeds)]]
    for name, seed in runs:
        disturbance, world_physics, band_start = conditions[name]
        if seed is not None:
            disturbance = dataclasses.replace(disturbance, noise_rad=0.001, noise_seed=seed)
            name = f'{name}, 1 mrad noise seed {seed}'
        for feedback in (True, False):
            config = dataclasses.replace(PlannerConfig(), windings=1, H_ref=args.h_ref,
                                         gli_feedback=feedback, **settings)
            run, _ = run_model(model, config, 20.0, 'physics', disturbance, start_right=start,
                               physics=world_physics, band_start=band_start)
            events = ', '.join(sorted({e for _, e in run.events})) or 'none'
            print(f'| {name} | {"on" if feedback else "off"} | {run.gli[0]:.2f} | '
                  f'{np.max(run.gli):.2f} | {run.gli[-1]:.2f} | {run.windings(model.levels)} | '
                  f'{events} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
