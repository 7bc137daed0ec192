"""bag_tool: look into klwind_ros bags and recover killed recordings (no ROS needed).

  ros2 run klwind_ros bag_tool summary BAG [BAG ...]
  ros2 run klwind_ros bag_tool recover BAG [-o OUT]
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
    args = parser.parse_args(argv)
    try:
        if args.command == 'summary':
            _summary(args.bags)
        else:
            _recover(args.bag, args.output)
    except (bagio.BagError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
