"""The planner against the physics band, on a model of the physics demonstrations (issue 16).

  python bench/physics_closed_loop.py [--bags bags/physics] [--model M]
                                      [--seconds 20] [--H-ref 0.22 0.30 0.38 0.45]
                                      [--controllers kl replay replay-closed-loop]
                                      [--set weight_gli_running=0 filter_sd_rad=0]

Trains a model on the physics demonstrations with the trainer's defaults (unless --model),
then runs the core closed loop (the planner's controller, the mock's arm, the physics world
of config/plunge.yaml) for one winding at each H_ref, from the first demonstration's start
pose, with the KL policy and the replay baselines; prints a markdown table (windings from the
physics band's GLI, |w_T - w_ref|, hand-distance RMSE and final hand distance, when the arm
first moves 0.05 rad and when the GLI first reaches the one-winding level, events).
The planner's settings are the main job's for a physics model (config/planner_physics.yaml:
a 17 s horizon, since the demonstrations last 16 to 19 s and the default 10 s ends in the
middle of their plunge), with --set on top.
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
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[1])
    p.add_argument('--bags', type=Path, default=REPO / 'bags' / 'physics')
    p.add_argument('--model', type=Path, help='a trained model (default: train one here)')
    p.add_argument('--seconds', type=float, default=20.0)
    p.add_argument('--H-ref', dest='h_ref', type=float, nargs='+',
                   default=[0.22, 0.30, 0.38, 0.45])
    p.add_argument('--windings', type=int, choices=(1, 2), default=1)
    p.add_argument('--controllers', nargs='+', default=['kl', 'replay', 'replay-closed-loop'])
    p.add_argument('--start', type=int, default=0, help='start at this demonstration\'s pose')
    p.add_argument('--set', nargs='+', default=[], metavar='NAME=VALUE',
                   help='planner settings beside config/planner_physics.yaml\'s, e.g. '
                   'weight_gli_running=0 lookahead=15')
    args = p.parse_args(argv)
    from klwind_ros.data.cli import parse_settings
    overrides = parse_settings(args.set)

    from klwind_ros.core.band.scene import load_scene
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.control.controller import windings_at
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.core.simulation import run_model
    from klwind_ros.data import bagio
    from klwind_ros.files import config_path
    from klwind_ros.data.profiles import world_profile
    from klwind_ros.data.training_data import demo_tracks
    from klwind_ros.data.training import profile_model
    profile = world_profile('physics')
    bags = sorted(Path(args.bags).glob('demo_*'))
    model, physics = profile_model(profile, args.model), profile.physics()
    geom = load_scene(config_path('scene.yaml'))
    demos = demo_tracks(bags, float(model.header['rate_hz']), geom)
    start = bagio.read_joint_states(bags[args.start], RIGHT_ARM).position[0]
    levels = model.levels
    settings = {**world_profile('physics').planner_settings(), **overrides}
    print(f'levels {levels}; start {bags[args.start].name}; settings {settings}', flush=True)
    print('\n| H_ref (m) | controller | windings | final GLI | abs(w_T - w_ref) | RMSE (cm) | '
          'final hand distance (m) | arm moves at (s) | wound at (s) | events |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for h in args.h_ref:
        for ctl in args.controllers:
            cfg = dataclasses.replace(PlannerConfig(), windings=args.windings, H_ref=h,
                                      **settings)
            run, _ = run_model(model, cfg, args.seconds, 'physics', start_right=start,
                               physics=physics, controller=ctl, demos=demos)
            g = float(run.gli[-1])
            rmse = float(np.sqrt(np.mean((run.hand_m - h) ** 2)))
            events = sorted({e for _, e in run.events})
            # when the arm is first 0.05 rad off its start, and when the GLI first comes within
            # 0.15 of the wanted level (the finite-horizon policy may put the plunge late)
            level = levels['single' if args.windings == 1 else 'double']
            moved = np.flatnonzero(np.abs(run.right - run.right[0]).max(axis=1) > 0.05)
            wound = np.flatnonzero(np.abs(run.gli - level) < 0.15)
            when = [f'{run.t_s[k[0]]:.1f}' if len(k) else '-' for k in (moved, wound)]
            print(f'| {h:.2f} | {ctl} | {windings_at(g, levels)} | {g:.2f} | '
                  f'{abs(g - level):.3f} | {100 * rmse:.1f} | '
                  f'{run.hand_m[-1]:.3f} | {when[0]} | {when[1]} | '
                  f'{", ".join(events) or "none"} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
