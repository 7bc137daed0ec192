"""The main job: the klwind_ros pipeline on the mock Baxter, on the embedded demonstrations.

  python -m klwind_ros.pipeline [--out DIR] [--demo bags/demo_00 ...]

What runs today (the stages that exist; the trainer and the planner come next):
  1. mock_baxter replays a shipped demonstration (bags/demo_00 by default) on
     /robot/joint_states at 1 kHz, and its winding world publishes the band polygon on
     /klwind/band, while the recorder records both, each node in its own process over DDS;
  2. the recorded bag is checked against the demonstration (every joint-state message, same
     positions, same order);
  3. the GLI and the hand distance of every recorded band polygon are computed, with the
     winding levels reached and any compatibility event, and plotted as in the paper's
     Fig. 6 (a: GLI, b: hand distance), with the joints.

The nodes run in a private ROS domain (not the one of any robot on the network) unless
``--domain-id`` is given. The last lines printed name the output folder.
"""
from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

import numpy as np

from . import bagio
from .band_series import BandSeries, read_band_series
from .core.joints import RIGHT_ARM
from .core.kinematics import BaxterKinematics
from .core.scene import load_scene
from .nodeutil import config_path
from .processes import node_env, record_replay

REPO = Path(__file__).resolve().parents[1]


def plot_demo(series: BandSeries, title: str, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    joints = series.joints
    t_joint = (joints.stamp_ns - series.stamp_ns[0]) * 1e-9
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    axes[0].plot(series.t_s, series.gli, color='tab:blue')
    axes[0].set_ylabel('GLI')
    axes[0].set_title(f'{title}: a) GLI, b) hand distance, c) right arm')
    axes[1].plot(series.t_s, series.hand_distance_m, color='tab:red')
    axes[1].set_ylabel('hand distance (m)')
    for j, name in enumerate(RIGHT_ARM):
        axes[2].plot(t_joint, joints.position[:, j], label=name)
    axes[2].set_ylabel('joint position (rad)')
    axes[2].set_xlabel('time (s)')
    axes[2].legend(ncol=4, fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m klwind_ros.pipeline',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, help='output folder (default out/main_<time>)')
    parser.add_argument('--demo', type=Path, nargs='+', default=[REPO / 'bags' / 'demo_00'],
                        help='demonstration bags to replay (default: bags/demo_00)')
    parser.add_argument('--domain-id', type=int, help='ROS domain for the nodes '
                        '(default: a private one)')
    args = parser.parse_args(argv)
    out = args.out or Path('out') / datetime.datetime.now().strftime('main_%Y%m%d_%H%M%S')
    if out.exists() and any(out.iterdir()):
        print(f'error: {out}: exists and is not empty, not overwriting it', file=sys.stderr)
        return 2
    for demo in args.demo:
        if not (demo / 'metadata.yaml').exists():
            print(f'error: {demo}: not a bag', file=sys.stderr)
            return 2
    out.mkdir(parents=True, exist_ok=True)
    env = node_env(args.domain_id, out / 'ros_log')
    geom = load_scene(config_path('scene.yaml'))
    kin = BaxterKinematics()
    t0 = time.monotonic()
    ok = True
    rows = []
    for k, demo in enumerate(args.demo):
        name = f'recorded_{demo.name}'
        print(f'[1/3] {demo.name}: mock_baxter replays it while the recorder records '
              f'/robot/joint_states and /klwind/band (ROS domain {env["ROS_DOMAIN_ID"]}) ...',
              flush=True)
        bag = record_replay(demo, out, name, env, timeout_s=120,
                            recorder_params={'topics': [bagio.BAND_TOPIC]},
                            mock_params={'wait_for_topics': [bagio.BAND_TOPIC]})
        print(f'[2/3] {demo.name}: checking the recording against the demonstration')
        source = bagio.read_joint_states(demo, RIGHT_ARM)
        got = bagio.read_joint_states(bag, RIGHT_ARM)
        same = (len(got.position) == len(source.position)
                and np.array_equal(got.position, source.position))
        ok &= same
        print(f'[3/3] {demo.name}: GLI and hand distance of every band polygon')
        series = read_band_series(bag, geom, kin)
        plot = out / f'{demo.name}_gli_hand_distance.png'
        plot_demo(series, demo.name, plot)
        rows.append((demo.name, len(got.position), len(source.position), same, series, plot))
    print('\n| demonstration | joint states recorded | identical | band samples | GLI start '
          '-> end | winding levels reached | hand distance (m) | events |')
    print('|---|---|---|---|---|---|---|---|')
    for name, n_got, n_src, same, s, _ in rows:
        turns = int(round(s.gli[-1] - s.gli[0]))
        print(f'| {name} | {n_got} of {n_src} | {"yes" if same else "NO"} | {len(s.gli)} | '
              f'{s.gli[0]:.2f} -> {s.gli[-1]:.2f} | {turns} | {s.hand_distance_m.min():.2f}-'
              f'{s.hand_distance_m.max():.2f} | {len(s.events)} |')
    print(f'\n{time.monotonic() - t0:.1f} s. Not built yet: trainer, planner, the paper\'s '
          'experiment (issues 4-6).')
    print(f'output folder: {out}')
    for row in rows:
        print(f'  bag: {out / ("recorded_" + row[0])}\n  plot: {row[5]}')
    return 0 if ok else 1


if __name__ == '__main__':
    raise SystemExit(main())
