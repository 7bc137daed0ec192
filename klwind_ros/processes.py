"""Run klwind_ros nodes as separate processes, as on a real robot (no launch system on PyPI)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path


def node_env(domain_id: int | None = None, log_dir: Path | None = None) -> dict:
    """Environment for node processes: this source tree importable, a private ROS domain
    (not the one of a robot on the network) unless one is given, logs in ``log_dir``."""
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    env['ROS_DOMAIN_ID'] = str(domain_id if domain_id is not None else 150 + os.getpid() % 80)
    if log_dir is not None:
        env.setdefault('ROS_LOG_DIR', str(Path(log_dir).resolve()))
    repo = str(Path(__file__).resolve().parents[1])
    env['PYTHONPATH'] = os.pathsep.join(p for p in (repo, env.get('PYTHONPATH', '')) if p)
    return env


def ros_args(params: dict) -> list[str]:
    """``--ros-args -p name:=value ...`` for a dict of parameters."""
    out = ['--ros-args']
    for key, value in params.items():
        if isinstance(value, bool):
            value = str(value).lower()
        elif isinstance(value, (list, tuple)):
            value = '[' + ','.join(f"'{v}'" if isinstance(v, str) else str(v)
                                   for v in value) + ']'
        out += ['-p', f'{key}:={value}']
    return out


def start_node(module: str, params: dict, log: Path, env: dict) -> subprocess.Popen:
    """``python -m klwind_ros.<module> --ros-args ...`` with its output in ``log``."""
    with open(log, 'w') as out:
        return subprocess.Popen([sys.executable, '-m', f'klwind_ros.{module}']
                                + ros_args(params), stdout=out, stderr=subprocess.STDOUT,
                                env=env)


def record_replay(source: Path, out_dir: Path, name: str, env: dict, timeout_s: float,
                  recorder_params: dict | None = None, mock_params: dict | None = None) -> Path:
    """Replay the bag ``source`` with mock_baxter while the recorder writes ``out_dir/name``;
    returns the new bag. Raises RuntimeError naming the log of a node that failed."""
    logs = {n: out_dir / f'{name}_{n}.log' for n in ('recorder', 'mock')}
    recorder = start_node('recorder', {'output_dir': str(out_dir), 'bag_name': name,
                                       **(recorder_params or {})}, logs['recorder'], env)
    mock = start_node('mock_baxter', {'mode': 'replay', 'bag': str(source),
                                      'wait_for_subscribers': 1, 'exit_when_done': True,
                                      **(mock_params or {})}, logs['mock'], env)
    try:
        if mock.wait(timeout_s) != 0:
            raise RuntimeError(f'mock_baxter failed, see {logs["mock"]}')
    finally:
        if recorder.poll() is None:
            recorder.send_signal(signal.SIGINT)     # the recorder closes its bag
        try:
            recorder.wait(60)
        except subprocess.TimeoutExpired:
            recorder.kill()
        if mock.poll() is None:
            mock.kill()
    if recorder.returncode != 0:
        raise RuntimeError(f'recorder failed, see {logs["recorder"]}')
    for log in logs.values():
        log.unlink()
    return out_dir / name
