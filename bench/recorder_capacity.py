"""Recorder capacity: loss and CPU share while recording 17-name joint states at high rates.

  .venv/bin/python bench/recorder_capacity.py [--seconds 60] [--rates 1000 2000 5000]

For each rate, mock_baxter (replay mode, rate factor = rate / 1 kHz) publishes a 1 kHz bag of the
real robot's 17 joint names for ``--seconds`` while the recorder records it, each in its own
process over DDS. Printed per rate: messages published, recorded, lost, and the recorder's CPU
time over its wall time while recording (100% = one core), from /proc.
"""
from __future__ import annotations

import argparse
import os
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


def run_rate(rate_hz: float, source: Path, n_source: int, work: Path, env: dict) -> dict:
    name = f'rate_{int(rate_hz)}'
    rec = node('recorder', {'output_dir': work, 'bag_name': name, 'status_period_s': 3600.0},
               work / f'{name}_rec.log', env)
    time.sleep(1.0)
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
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix='klwind_bench_rec_'))
    env = dict(os.environ, PYTHONPATH=str(REPO), ROS_DOMAIN_ID=str(230 - os.getpid() % 20),
               ROS_LOG_DIR=str(work / 'log'), PYTHONUNBUFFERED='1')
    print(f'recorder capacity, {os.cpu_count()} cores, work folder {work}')
    results = []
    for rate in args.rates:
        n = int(args.seconds * rate)
        # a 1 kHz source whose replay at rate/1000 gives `rate` for `seconds`
        source = work / f'source_{int(rate)}'
        n_src = n
        t_ns = 1_700_000_000_000_000_000 + np.arange(n_src, dtype=np.int64) * 1_000_000
        pos = np.random.default_rng(0).uniform(-1, 1, (n_src, len(BAXTER_JOINT_STATE_NAMES)))
        bagio.write_joint_states(source, t_ns, BAXTER_JOINT_STATE_NAMES, pos, pos * 0)
        r = run_rate(rate, source, n_src, work, env)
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
