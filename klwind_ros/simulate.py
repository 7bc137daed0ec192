"""simulate: what would this model do? The planner and the mock Baxter in closed loop, no ROS.

  python -m klwind_ros.simulate --model model.npz --windings 2 --H-ref 0.35 [--json]
  python -m klwind_ros.simulate --model model.npz --w-ref 2.2 --H-ref 0.30 --noise-rad 0.005

The same controller as the planner node, with the same defaults (``PlannerConfig``), against
the same simulated arm as mock_baxter's servo mode and a band world, in simulated time
(deterministic; about 6 times faster than real time at K = 2000). It prints the windings
reached, the final GLI and abs(w_T - w_ref), the hand-distance RMSE and final hand distance,
the events and the commands the limiter clamped; ``--json`` prints one JSON object instead.
The run starts at ``--start`` (default: the demonstrations' start, ``config/poses.yaml``).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from .core.band.physics import PhysicsDiverged
from .core.band.scene import scene_from_dict
from .core.band.world import WorldKind
from .core.control.baselines import ControllerKind
from .core.control.config import PlannerConfig
from .core.control.controller import describe_target
from .core.robot.arm import Disturbance
from .core.simulation import run_model
from .data import model_file
from .data.cli import OneLineParser
from .data.config import load_poses
from .data.default_model import default_model


def _angles(text: str) -> tuple:
    try:
        values = tuple(float(v) for v in text.split(','))
    except ValueError:
        values = ()
    if len(values) != 7 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f'expected 7 comma-separated finite angles (rad, '
                                         f's0..w2), got {text!r}')
    return values


def _finite(kind, lo=-math.inf, hi=math.inf):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected a number, got {text!r}') from None
        if not (math.isfinite(value) and lo <= value <= hi):
            raise argparse.ArgumentTypeError(f'{text} is outside [{lo}, {hi}]')
        return value
    return parse


def parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog='python -m klwind_ros.simulate',
                                description=__doc__.split('\n\n')[0],
                                epilog=__doc__.split('\n\n', 2)[2],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--model', help='model file from the trainer (.npz); default: the default '
                   'model, trained once from the shipped demonstrations and cached')
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument('--windings', type=int, choices=(1, 2),
                        help="windings to reach (w_ref from the model's measured level)")
    target.add_argument('--w-ref', type=_finite(float), help='target GLI')
    p.add_argument('--H-ref', dest='H_ref', type=_finite(float, 0.0, 2.0), required=True,
                   help='target hand distance, m')
    p.add_argument('--seconds', type=_finite(float, 0.01, 600.0), default=13.0,
                   help='length of the run, s (default 13; the horizon is 10 s at 100 Hz)')
    p.add_argument('--noise-rad', type=_finite(float, 0.0, 0.1), default=0.0,
                   help='std of the noise on the reported joint positions, rad')
    p.add_argument('--noise-seed', type=int, default=0, help='seed of that noise')
    p.add_argument('--latency-s', type=_finite(float, 0.0, 1.0), default=0.0,
                   help='commands take effect this much later, s')
    p.add_argument('--push-at-s', type=_finite(float, 0.0), help='push the arm this long '
                   'after the first command, s (with --push-rad)')
    p.add_argument('--push-rad', type=_angles,
                   help='the push: a,b,c,d,e,f,g rad (s0..w2)')
    p.add_argument('--start-offset-rad', type=_angles,
                   help='start this far from the start pose: a,...,g rad')
    p.add_argument('--world', choices=[k.value for k in WorldKind],
                   default=WorldKind.KINEMATIC.value, help='band world (default kinematic)')
    p.add_argument('--band-start', choices=('hooked', 'wound1', 'wound2'), default='hooked',
                   help='how the band starts (physics and kinematic worlds)')
    p.add_argument('--controller', choices=[k.value for k in ControllerKind],
                   default=ControllerKind.KL.value,
                   help='kl (the planner, default), or a baseline: replay (open-loop replay '
                   'of the demonstration nearest H_ref), replay-closed-loop (the same, tracked)')
    p.add_argument('--no-gli-feedback', action='store_true',
                   help='filter the belief with the joints only')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    return p


def main(argv=None) -> int:
    p = parser()
    args = p.parse_args(argv)
    if (args.push_at_s is None) != (args.push_rad is None):
        p.error('--push-at-s and --push-rad go together')
    try:
        if args.model:
            model = model_file.load(args.model)
        else:
            model, path = default_model(log=lambda line: print(line, file=sys.stderr))
            args.model = str(path)
    except (ValueError, OSError) as exc:
        print(f'error: --model: {exc}', file=sys.stderr)
        return 2
    settings = {'windings': args.windings} if args.windings else {'w_ref': args.w_ref}
    try:
        # the tick defaults are 100 Hz durations: kept in seconds for a model at another rate
        config = PlannerConfig(H_ref=args.H_ref, gli_feedback=not args.no_gli_feedback,
                               **settings).scaled_to(float(model.header['rate_hz']))
        disturbance = Disturbance(args.noise_rad, args.noise_seed, args.latency_s,
                                  args.push_at_s, args.push_rad or (0.0,) * 7)
        start = np.array(load_poses()['start_right'])
        if args.start_offset_rad:
            start = start + np.array(args.start_offset_rad)
        demos = None
        if args.controller != ControllerKind.KL.value:
            from .data.default_model import shipped_bags
            from .data.training_data import demo_tracks
            bags = [Path(d['bag']) for d in model.header['data']]
            bags = bags if all(b.exists() for b in bags) else shipped_bags()
            demos = demo_tracks(bags, float(model.header['rate_hz']),
                                scene_from_dict(model.header['scene']))
        run, controller = run_model(model, config, args.seconds, args.world, disturbance,
                                    start, band_start=args.band_start,
                                    controller=args.controller, demos=demos)
    except PhysicsDiverged as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    except ValueError as exc:
        print(f'error: {str(exc).replace("parameter H_ref", "--H-ref")}', file=sys.stderr)
        return 2
    result = {
        'model': str(args.model), 'world': args.world, 'controller': args.controller,
        'seconds': args.seconds,
        'windings_wanted': args.windings, 'w_ref': controller.w_ref_, 'H_ref_m': args.H_ref,
        'windings_reached': run.windings(model.levels), 'gli_final': float(run.gli[-1]),
        'gli_error': float(abs(run.gli[-1] - controller.w_ref_)),
        'hand_rmse_m': run.hand_rmse_m(args.H_ref), 'hand_final_m': float(run.hand_m[-1]),
        'events': [{'t_s': (tick + 1) / controller.rate_hz, 'event': e}
                   for tick, e in run.events],
        'commands': int(np.isfinite(run.commands).all(axis=1).sum()),
        'commands_clamped': run.clamped,
        'tension_final_n': None if np.isnan(run.tension_n[-1]) else float(run.tension_n[-1]),
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(f'{args.model}: w_ref {controller.w_ref_:.3f}, H_ref {args.H_ref:.3f} m, '
          f'{args.seconds:g} s in the {args.world} world')
    print(f'  ({describe_target(controller.w_ref_, model.levels)[0]})')
    print(f'  windings reached  {result["windings_reached"]}')
    print(f'  final GLI         {result["gli_final"]:.3f} (abs(w_T - w_ref) '
          f'{result["gli_error"]:.3f})')
    print(f'  hand distance     RMSE {100 * result["hand_rmse_m"]:.1f} cm, final '
          f'{result["hand_final_m"]:.3f} m')
    print(f'  events            {len(result["events"])}'
          + (f' (first: {result["events"][0]["event"]} at {result["events"][0]["t_s"]:.2f} s)'
             if result['events'] else ''))
    print(f'  commands          {result["commands"]}, {run.clamped} clamped by the limiter')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
