"""simulate: what would this model do? The planner and the mock Baxter in closed loop, no ROS.

  python -m klwind_ros.simulate --model model.npz --windings 2 --H-ref 0.35 [--json]
  python -m klwind_ros.simulate --model model.npz --w-ref 2.2 --H-ref 0.30 --noise-rad 0.005

The same controller as the planner node, with the same defaults (``PlannerConfig`` under the
model's world profile: a physics model runs in its physics world with its settings), against
the same simulated arm as mock_baxter's servo mode and a band world, in simulated time
(deterministic; about 6 times faster than real time at K = 2000). It prints the windings
reached, the final GLI and abs(w_T - w_ref), the hand-distance RMSE and final hand distance,
the events and the commands the limiter clamped; ``--json`` prints one JSON object instead.
The run starts at the demonstrations' start (``config/poses.yaml``), or with ``--start-bag``
at the right arm's first recorded pose in a bag (the user's own robot, before arming it).

A dry run of the planner's own settings: ``--params-file`` takes the planner's ROS parameter
files (``ros__parameters`` of ``planner``, later files winning, as ``--params-file`` does for
the node); the explicit flags here win over them, and the node-only parameters (interface,
topics, autostart) have no meaning here and are named on stderr:

  python -m klwind_ros.simulate --params-file my_planner.yaml --start-bag bags/my_run
"""
from __future__ import annotations

import argparse
import dataclasses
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
from .files import load_poses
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
    target = p.add_mutually_exclusive_group()
    target.add_argument('--windings', type=int, choices=(1, 2),
                        help="windings to reach (w_ref from the model's measured level); "
                        'this or --w-ref, here or in a --params-file')
    target.add_argument('--w-ref', type=_finite(float), help='target GLI')
    p.add_argument('--H-ref', dest='H_ref', type=_finite(float, 0.0, 2.0),
                   help='target hand distance, m (here or in a --params-file)')
    p.add_argument('--params-file', nargs='+', default=[], metavar='FILE',
                   help="the planner's ROS parameter files (its settings and model)")
    p.add_argument('--start-bag', metavar='BAG',
                   help="start at the right arm's first pose recorded in this bag")
    p.add_argument('--seconds', type=_finite(float, 0.01, 600.0),
                   help='length of the run, s (default: the model\'s world profile\'s case '
                   'length, config/profiles.yaml: 13 s for a kinematic model, 20 s for a '
                   'physics one, 25 s for two windings)')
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
                   help='band world (default: the world the model was trained in, from its '
                   'profile, with that world\'s physics)')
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


#: planner node parameters that are not settings of the controller: no meaning in simulate
NODE_ONLY = ('command_interface', 'command_topic', 'joint_states_topic', 'band_topic',
             'band_frame_id', 'band_max_vertices', 'band_timeout_s', 'autostart',
             'use_sim_time')


def planner_settings(paths) -> tuple[dict, str | None]:
    """The controller settings and the model of the planner's parameter files (later files
    win); the node-only parameters are named on stderr; ValueError naming the file for a
    name the planner does not have."""
    from .core.control.config import names
    from .data.config import load_node_params
    settings: dict = {}
    model = None
    for path in paths:
        params = load_node_params(path)
        unknown = sorted(set(params) - set(names()) - set(NODE_ONLY) - {'model'})
        if unknown:
            raise ValueError(f'{path}: not planner parameters: {unknown}')
        ignored = sorted(set(params) & set(NODE_ONLY))
        if ignored:
            print(f'{path}: node parameters without meaning here: {", ".join(ignored)}',
                  file=sys.stderr)
        model = params.get('model') or model
        settings.update({k: v for k, v in params.items() if k in names()})
    return settings, model


def bag_start(bag) -> np.ndarray:
    """The right arm's first recorded pose (7,) in ``bag``, rad."""
    from .core.robot.joints import RIGHT_ARM
    from .data import bagio
    series = bagio.read_joint_states(bag, RIGHT_ARM)
    q = np.asarray(series.position[0], dtype=float)
    if not np.all(np.isfinite(q)):
        raise ValueError(f'{bag}: the first right-arm pose is not finite')
    return q


def main(argv=None) -> int:
    p = parser()
    args = p.parse_args(argv)
    if (args.push_at_s is None) != (args.push_rad is None):
        p.error('--push-at-s and --push-rad go together')
    try:
        settings, file_model = planner_settings(args.params_file)
    except ValueError as exc:
        print(f'error: --params-file: {exc}', file=sys.stderr)
        return 2
    args.model = args.model or file_model
    if args.H_ref is not None:
        settings['H_ref'] = args.H_ref
    if args.windings or args.w_ref is not None:
        settings.pop('windings', None)
        settings.pop('w_ref', None)
        settings.update({'windings': args.windings} if args.windings else {'w_ref': args.w_ref})
    if args.no_gli_feedback:
        settings['gli_feedback'] = False
    # the planner node falls back to its defaults; without its files a target is asked for
    if not args.params_file and ('H_ref' not in settings
                                 or not ({'windings', 'w_ref'} & set(settings))):
        p.error('a target is needed: --windings or --w-ref, and --H-ref (or the planner\'s '
                '--params-file)')
    try:
        start = np.array(load_poses()['start_right'])
        if args.start_bag:
            start = bag_start(args.start_bag)
    except (ValueError, OSError) as exc:
        print(f'error: --start-bag: {exc}', file=sys.stderr)
        return 2
    try:
        if args.model:
            model = model_file.load(args.model)
        else:
            model, path = default_model(log=lambda line: print(line, file=sys.stderr))
            args.model = str(path)
    except (ValueError, OSError) as exc:
        print(f'error: --model: {exc}', file=sys.stderr)
        return 2
    try:
        profile = model.profile
    except ValueError as exc:
        print(f'error: --model: {exc}', file=sys.stderr)
        return 2
    if profile.note:
        print(profile.note, file=sys.stderr)
    # the model's world and its settings unless asked otherwise (flags and files win)
    physics = profile.physics
    if args.world is None:
        args.world = profile.world
    elif args.world != profile.world:
        physics = None          # another world than the model's: that world's own physics
    if args.world == WorldKind.PHYSICS.value and physics is None:
        from .core.band.physics import load_physics
        from .files import config_path
        physics = load_physics(config_path('scene.yaml'))      # the plain scene's
    if args.seconds is None:
        args.seconds = profile.case_seconds(settings.get('windings') or 1)
    if not args.start_bag and profile.world == WorldKind.PHYSICS.value:
        # the physics demonstrations start at the plunge's home, not at the kinematic ones'
        # start: the first pose of the first training bag still here (the main job's start)
        bags = [Path(d['bag']) for d in model.header['data'] if Path(d['bag']).exists()]
        if bags:
            start = bag_start(bags[0])
    settings = {**profile.planner, **settings}
    try:
        # the tick defaults are 100 Hz durations: kept in seconds for a model at another rate
        config = PlannerConfig(**settings).scaled_to(float(model.header['rate_hz']))
        disturbance = Disturbance(args.noise_rad, args.noise_seed, args.latency_s,
                                  args.push_at_s, args.push_rad or (0.0,) * 7)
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
                                    start, band_start=args.band_start, physics=physics,
                                    controller=args.controller, demos=demos)
    except PhysicsDiverged as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    except (ValueError, TypeError) as exc:
        print(f'error: {str(exc).replace("parameter H_ref", "--H-ref")}', file=sys.stderr)
        return 2
    result = {
        'model': str(args.model), 'world': args.world, 'profile': profile.name,
        'object_shape': physics.object_shape if physics else None,
        'controller': args.controller,
        'seconds': args.seconds,
        'windings_wanted': settings.get('windings'), 'w_ref': controller.w_ref_,
        'H_ref_m': config.H_ref, 'start_right': [float(v) for v in start],
        'windings_reached': run.windings(model.levels), 'gli_final': float(run.gli[-1]),
        'gli_error': float(abs(run.gli[-1] - controller.w_ref_)),
        'hand_rmse_m': run.hand_rmse_m(config.H_ref), 'hand_final_m': float(run.hand_m[-1]),
        'events': [{'t_s': (tick + 1) / controller.rate_hz, 'event': e}
                   for tick, e in run.events],
        'commands': int(np.isfinite(run.commands).all(axis=1).sum()),
        'commands_clamped': run.clamped,
        'tension_final_n': None if np.isnan(run.tension_n[-1]) else float(run.tension_n[-1]),
        'planner': dataclasses.asdict(config),         # the settings the controller ran with
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(f'{args.model}: w_ref {controller.w_ref_:.3f}, H_ref {config.H_ref:.3f} m, '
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
