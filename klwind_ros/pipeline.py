"""The main job: the whole klwind_ros pipeline on the mock Baxter, on the embedded data.

  python -m klwind_ros.pipeline [--out DIR] [--seconds S]

What runs today (the stages that exist):
  1. a source demonstration: a smooth right-arm motion within the URDF limits, written as a
     bag at 1 kHz (a stand-in for the winding demonstrations, which are not built yet);
  2. mock_baxter replays it on /robot/joint_states over DDS while the recorder records it,
     each in its own process, as on a real robot;
  3. the recorded bag is checked against the source (every message, same positions, same
     order), summarised, and its joint trajectories plotted.

The nodes run in a private ROS domain (not the one of any robot on the network) unless
``--domain-id`` is given. The last lines printed name the output folder.
"""
from __future__ import annotations

import argparse
import datetime
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import bagio
from .core.joints import BAXTER_JOINT_STATE_NAMES, NEUTRAL_ARM, RIGHT_ARM
from .core.kinematics import BaxterKinematics


def stand_in_motion(seconds: float, rate_hz: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A smooth periodic right-arm motion around the neutral pose, within the URDF limits.

    Returns ``t_s`` (N,) and ``position`` (N, 17) in the real robot's joint-state order.
    """
    rng = np.random.default_rng(seed)
    limits = BaxterKinematics().arm_limits('right')
    t = np.arange(int(round(seconds * rate_hz))) / rate_hz
    amplitude = rng.uniform(0.1, 0.3, size=7)
    phase = rng.uniform(0, 2 * np.pi, size=7)
    right = np.asarray(NEUTRAL_ARM) + amplitude * np.sin(2 * np.pi * 0.2 * t[:, None] + phase)
    right = limits.clip(right)
    position = np.zeros((len(t), len(BAXTER_JOINT_STATE_NAMES)))
    for j, name in enumerate(BAXTER_JOINT_STATE_NAMES):
        if name in RIGHT_ARM:
            position[:, j] = right[:, RIGHT_ARM.index(name)]
        elif name.startswith('left_'):
            position[:, j] = NEUTRAL_ARM[RIGHT_ARM.index('right_' + name[5:])]
    return t, position


def _node(module: str, params: dict, log: Path, env: dict) -> subprocess.Popen:
    cmd = [sys.executable, '-m', f'klwind_ros.{module}', '--ros-args']
    for key, value in params.items():
        value = str(value).lower() if isinstance(value, bool) else value
        cmd += ['-p', f'{key}:={value}']
    return subprocess.Popen(cmd, stdout=open(log, 'w'), stderr=subprocess.STDOUT, env=env)


def record_replay(source: Path, out_dir: Path, name: str, env: dict, timeout_s: float) -> Path:
    """Replay ``source`` with mock_baxter while the recorder writes ``out_dir/name``."""
    recorder = _node('recorder', {'output_dir': out_dir, 'bag_name': name},
                     out_dir / f'{name}_recorder.log', env)
    mock = _node('mock_baxter', {'mode': 'replay', 'bag': source, 'wait_for_subscribers': 1,
                                 'exit_when_done': True}, out_dir / f'{name}_mock.log', env)
    try:
        if mock.wait(timeout_s) != 0:
            raise RuntimeError(f'mock_baxter failed, see {out_dir / f"{name}_mock.log"}')
    finally:
        recorder.send_signal(2)  # SIGINT: the recorder closes its bag
        recorder.wait(30)
        if mock.poll() is None:
            mock.kill()
    if recorder.returncode != 0:
        raise RuntimeError(f'recorder failed, see {out_dir / f"{name}_recorder.log"}')
    return out_dir / name


def plot_joints(series: bagio.JointStateSeries, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    t = (series.log_time_ns - series.log_time_ns[0]) * 1e-9
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for j, name in enumerate(series.names):
        ax.plot(t, series.position[:, j], label=name)
    ax.set_xlabel('time (s)')
    ax.set_ylabel('joint position (rad)')
    ax.set_title('right arm, as recorded from the mock Baxter')
    ax.legend(ncol=4, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m klwind_ros.pipeline',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, help='output folder (default out/main_<time>)')
    parser.add_argument('--seconds', type=float, default=10.0, help='demonstration length, s')
    parser.add_argument('--seed', type=int, default=0, help='seed of the source motion')
    parser.add_argument('--domain-id', type=int, help='ROS domain for the nodes '
                        '(default: a private one)')
    args = parser.parse_args(argv)
    out = args.out or Path('out') / datetime.datetime.now().strftime('main_%Y%m%d_%H%M%S')
    if out.exists() and any(out.iterdir()):
        print(f'error: {out}: exists and is not empty, not overwriting it', file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    env['ROS_DOMAIN_ID'] = str(args.domain_id if args.domain_id is not None
                               else 150 + os.getpid() % 80)
    env.setdefault('ROS_LOG_DIR', str(out.resolve() / 'ros_log'))
    repo = str(Path(__file__).resolve().parents[1])
    env['PYTHONPATH'] = os.pathsep.join([repo, env.get('PYTHONPATH', '')]).rstrip(os.pathsep)

    t0 = time.monotonic()
    print(f'[1/3] source motion: {args.seconds:g} s at 1 kHz (stand-in for a demonstration)')
    t_s, position = stand_in_motion(args.seconds, 1000.0, args.seed)
    t_ns = 1_700_000_000_000_000_000 + np.round(t_s * 1e9).astype(np.int64)
    source = bagio.write_joint_states(out / 'source', t_ns, BAXTER_JOINT_STATE_NAMES, position,
                                      np.gradient(position, t_s, axis=0))
    print(f'[2/3] mock_baxter replays it while the recorder records (ROS domain '
          f'{env["ROS_DOMAIN_ID"]}) ...', flush=True)
    bag = record_replay(source, out, 'recorded', env, timeout_s=args.seconds * 3 + 60)
    print('[3/3] checking and summarising the recorded bag')
    series = bagio.read_joint_states(bag, RIGHT_ARM)
    idx = [BAXTER_JOINT_STATE_NAMES.index(n) for n in RIGHT_ARM]
    lost = len(position) - len(series.position)
    same = lost == 0 and np.array_equal(series.position, position[:, idx])
    from .bag_tool import _summary
    _summary([bag])
    plot_joints(series, out / 'recorded_right_arm.png')
    print(f'\nrecorded {len(series.position)} of {len(position)} messages, lost {lost}, '
          f'positions {"identical" if same else "DIFFERENT"}; {time.monotonic() - t0:.1f} s')
    print('Not built yet: winding demonstrations, trainer, planner (issues 3-6).')
    print(f'output folder: {out}')
    print(f'  bag: {bag}\n  plot: {out / "recorded_right_arm.png"}')
    return 0 if same else 1


if __name__ == '__main__':
    raise SystemExit(main())
