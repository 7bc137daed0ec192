"""bag_tool: look into klwind_ros bags, recover killed recordings, score runs (no ROS needed).

  ros2 run klwind_ros bag_tool summary BAG [BAG ...]
  ros2 run klwind_ros bag_tool recover BAG [-o OUT]
  ros2 run klwind_ros bag_tool score BAG --windings N --H-ref H [--model M] [--json OUT]
"""
from __future__ import annotations

import sys

import numpy as np

from .core.robot.joints import RIGHT_ARM
from .data import bagio
from .data.cli import OneLineParser


def _summary(paths) -> None:
    for path in paths:
        info = bagio.summarize(path)
        print(f'{info["path"]}: {info["messages"]} messages over {info["duration_s"]:.3f} s')
        for topic, t in info['topics'].items():
            print(f'  {topic:32s} {t["type"]:36s} {t["count"]:8d} msgs  {t["rate_hz"]:9.1f} Hz')
        if bagio.JOINT_STATES_TOPIC in info['topics']:
            try:
                series = bagio.read_joint_states(path, RIGHT_ARM)
            except bagio.BagError as exc:
                print(f'  right arm: {exc}')
                continue
            lo, hi = series.position.min(axis=0), series.position.max(axis=0)
            print(f'  right arm: {len(series.position)} samples '
                  f'({series.skipped} messages without it)')
            for name, a, b in zip(RIGHT_ARM, lo, hi):
                print(f'    {name:10s} [{a:+.3f}, {b:+.3f}] rad  '
                      f'range {np.degrees(b - a):6.1f} deg')


def _recover(path, out) -> None:
    report = bagio.recover(path, out)
    total = sum(report.counts.values())
    state = 'torn tail dropped' if report.truncated else 'file was complete'
    print(f'recovered {total} messages from {report.source} into {report.output} ({state})')
    for topic, n in report.counts.items():
        print(f'  {topic}: {n}')


def _score(args) -> int:
    """The main job's measures of one recorded run; 0 if it meets the targets, 1 if not."""
    import json
    from pathlib import Path

    from .core.band.scene import load_scene
    from .core.robot.kinematics import BaxterKinematics
    from .data import model_file
    from .files import config_path
    from .job.cases import Source, evaluate_case
    from .job.report import table
    out = Path(args.json) if args.json else None
    if out is not None and out.exists() and not args.force:
        raise OSError(f'{out}: exists (--force to overwrite)')       # before the work
    if args.model:
        model = model_file.load(args.model)
    else:
        from .data.default_model import default_model
        model, _ = default_model(log=lambda line: print(line, file=sys.stderr))
    geom = load_scene(args.scene or config_path('scene.yaml'))
    bag = Path(args.bag)
    result = evaluate_case(bag, bag.name, 'recorded run', args.windings, args.hand_ref, model,
                           args.velocity_scale, geom, BaxterKinematics(), Source(args.source))
    print(table([result]))
    print(f'measured from: {result.measured_by} ('
          + ('the simulated world\'s klwind/gli, hand_distance and events)'
             if result.measured_by == 'world' else
             'the recorded band polygons and joint states; no events are measured)'))
    if out is not None:
        tmp = out.with_name(out.name + '.tmp')
        tmp.write_text(json.dumps(result.to_dict(), indent=1) + '\n')
        tmp.replace(out)
    return 0 if result.meets_targets else 1


def main(argv=None) -> int:
    parser = OneLineParser(
        prog='bag_tool', description='Summaries of klwind_ros bags and recovery of recordings '
        'whose recorder was killed (SIGKILL, power loss): every complete chunk is kept.')
    sub = parser.add_subparsers(dest='command', required=True)
    p = sub.add_parser('summary', help='topics, counts, rates and right-arm joint ranges')
    p.add_argument('bags', nargs='+', help='bag directories or .mcap files')
    p = sub.add_parser('recover', help='write a valid bag from a killed recording')
    p.add_argument('bag', help='bag directory (metadata.yaml may be missing) or .mcap file')
    p.add_argument('-o', '--output', help='new bag directory (default: <bag>_recovered)')
    from .core.control.config import PlannerConfig
    from .job.cases import TARGETS
    p = sub.add_parser(
        'score', help='a recorded run (real or mock) scored as the main job scores its cases',
        description='Windings reached, final GLI, abs(w_T - w_ref), hand-distance RMSE '
        '(over the whole run from the planner\'s first command), commands, clamped ticks and '
        f'events, against the targets (abs(w_T - w_ref) <= {TARGETS["gli_error"]}, RMSE <= '
        f'{TARGETS["hand_rmse_m"]} m, the intended count, no event but slip). Exit 0 if the '
        'run meets them, 1 if not, 2 on bad input.')
    p.add_argument('bag', help='bag directory of the run (recorded with the planner running)')
    p.add_argument('--windings', type=int, choices=(1, 2), required=True,
                   help='the windings the planner was asked for')
    p.add_argument('--H-ref', dest='hand_ref', type=float, required=True,
                   help='the hand distance the planner was asked to hold, m')
    p.add_argument('--model', help='the model the planner ran (its GLI levels give w_ref and '
                   'the count; default: the default model)')
    p.add_argument('--scene', help='the scene file (default: config/scene.yaml)')
    p.add_argument('--velocity-scale', type=float, default=PlannerConfig().velocity_scale,
                   help='the planner\'s velocity_scale, for the clamped count (default '
                   '%(default)s)')
    p.add_argument('--source', choices=('auto', 'world', 'band'), default='auto',
                   help='GLI and hand distance from the simulated world\'s topics (world), '
                   'from the band polygons and joint states (band: a real run), or whichever '
                   'the bag has (auto, default)')
    p.add_argument('--json', help='also write the scores to this file')
    p.add_argument('--force', action='store_true', help='overwrite --json if it exists')
    args = parser.parse_args(argv)
    try:
        if args.command == 'summary':
            _summary(args.bags)
        elif args.command == 'score':
            return _score(args)
        else:
            _recover(args.bag, args.output)
    except (bagio.BagError, OSError, ValueError, RuntimeError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
