"""Recorder capacity: loss and CPU share while recording 17-name joint states at high rates.

  .venv/bin/python bench/recorder_capacity.py [--seconds 60] [--rates 1000 2000 5000]
      [--publisher mock|raw]

For each rate, a publisher sends the real robot's 17-name joint states for ``--seconds``
while the recorder records them, each in its own process over DDS: ``mock`` (default),
mock_baxter replaying a 1 kHz bag at rate factor rate / 1 kHz; ``raw``, a process of this
script publishing pre-serialized messages (one template, its stamp patched per message) on a
busy-wait clock, for rates mock_baxter's Python replay does not reach (about 2 kHz on some
days). Printed per rate: messages published, recorded, lost, and the recorder's CPU time over
its wall time while recording (100% = one core), from /proc.
"""
from __future__ import annotations

import argparse
import atexit
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES  # noqa: E402
from klwind_ros.data import bagio  # noqa: E402


def cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def node(module, params, log, env):
    cmd = [sys.executable, '-m', f'klwind_ros.{module}', '--ros-args']
    for k, v in params.items():
        cmd += ['-p', f'{k}:={str(v).lower() if isinstance(v, bool) else v}']
    return subprocess.Popen(cmd, stdout=open(log, 'w'), stderr=subprocess.STDOUT, env=env)


def publish_raw(rate_hz: float, count: int) -> int:
    """The ``raw`` publisher (run as ``--_publish RATE COUNT``): ``count`` joint states at
    ``rate_hz`` once a subscriber is matched, the log lines mock_baxter's replay writes."""
    import struct

    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    rclpy.init()
    node_ = rclpy.create_node('raw_publisher')
    pub = node_.create_publisher(JointState, '/robot/joint_states',
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    while pub.get_subscription_count() < 1:
        time.sleep(0.01)
    template = bytearray(serialize_message(JointState(
        name=list(BAXTER_JOINT_STATE_NAMES), position=[0.1] * 17, velocity=[0.0] * 17)))
    print('replay started', flush=True)
    t0, period = time.monotonic(), 1.0 / rate_hz
    for i in range(count):
        while time.monotonic() < t0 + i * period:
            pass
        stamp = 1_700_000_000_000_000_000 + i * int(period * 1e9)
        struct.pack_into('<iI', template, 4, stamp // 1_000_000_000, stamp % 1_000_000_000)
        pub.publish(bytes(template))
    pub.wait_for_all_acked()
    print(f'replay finished: {count} messages published', flush=True)
    node_.destroy_node()
    rclpy.try_shutdown()
    return 0


def run_rate(rate_hz: float, source: Path, n_source: int, work: Path, env: dict,
             publisher: str = 'mock') -> dict:
    name = f'rate_{int(rate_hz)}'
    rec = node('recorder', {'output_dir': work, 'bag_name': name, 'status_period_s': 3600.0},
               work / f'{name}_rec.log', env)
    time.sleep(1.0)
    if publisher == 'raw':
        mock = subprocess.Popen([sys.executable, __file__, '--_publish', str(rate_hz),
                                 str(n_source)], stdout=open(work / f'{name}_mock.log', 'w'),
                                stderr=subprocess.STDOUT, env=env)
    else:
        mock = node('mock_baxter', {'mode': 'replay', 'bag': source, 'wait_for_subscribers': 1,
                                    'exit_when_done': True, 'rate_factor': rate_hz / 1000.0},
                    work / f'{name}_mock.log', env)
    # CPU share measured over the replay itself, not over start-up
    while 'replay started' not in (work / f'{name}_mock.log').read_text():
        time.sleep(0.05)
    c0, t0 = cpu_seconds(rec.pid), time.monotonic()
    while 'replay finished' not in (work / f'{name}_mock.log').read_text():
        time.sleep(0.01)
    c1, t1 = cpu_seconds(rec.pid), time.monotonic()
    mock.wait()
    time.sleep(1.0)
    rec.send_signal(signal.SIGINT)
    rec.wait(60)
    published = int((work / f'{name}_mock.log').read_text().split('replay finished: ')[1]
                    .split()[0])
    info = bagio.summarize(work / name)
    recorded = info['messages']
    return {'rate_hz': rate_hz, 'published': published, 'recorded': recorded,
            'lost': published - recorded, 'cpu_percent': 100 * (c1 - c0) / (t1 - t0),
            'achieved_hz': (recorded - 1) / info['duration_s']}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--rates', type=float, nargs='+', default=[1000.0, 2000.0, 5000.0])
    parser.add_argument('--publisher', choices=('mock', 'raw'), default='mock')
    parser.add_argument('--_publish', nargs=2, type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._publish:
        return publish_raw(args._publish[0], int(args._publish[1]))
    work = Path(tempfile.mkdtemp(prefix='klwind_bench_rec_'))
    atexit.register(shutil.rmtree, work, ignore_errors=True)      # bags of up to 1 GB
    env = dict(os.environ, PYTHONPATH=str(REPO), ROS_DOMAIN_ID=str(230 - os.getpid() % 20),
               ROS_LOG_DIR=str(work / 'log'), PYTHONUNBUFFERED='1')
    print(f'recorder capacity, {os.cpu_count()} cores, work folder {work}')
    results = []
    for rate in args.rates:
        n = int(args.seconds * rate)
        # a 1 kHz source whose replay at rate/1000 gives `rate` for `seconds`
        source = work / f'source_{int(rate)}'
        n_src = n
        if args.publisher == 'mock':
            t_ns = 1_700_000_000_000_000_000 + np.arange(n_src, dtype=np.int64) * 1_000_000
            pos = np.random.default_rng(0).uniform(-1, 1,
                                                   (n_src, len(BAXTER_JOINT_STATE_NAMES)))
            bagio.write_joint_states(source, t_ns, BAXTER_JOINT_STATE_NAMES, pos, pos * 0)
        r = run_rate(rate, source, n_src, work, env, args.publisher)
        results.append(r)
        print(f'  {r["rate_hz"]:7.0f} Hz target ({r["achieved_hz"]:7.0f} Hz achieved): '
              f'published {r["published"]}, recorded {r["recorded"]}, lost {r["lost"]}, '
              f'recorder CPU {r["cpu_percent"]:.1f}% of one core', flush=True)
    print('\n| rate (Hz) | achieved (Hz) | published | recorded | lost | recorder CPU (% core) |')
    print('|---|---|---|---|---|---|')
    for r in results:
        print(f'| {r["rate_hz"]:.0f} | {r["achieved_hz"]:.0f} | {r["published"]} | '
              f'{r["recorded"]} | {r["lost"]} | {r["cpu_percent"]:.1f} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
