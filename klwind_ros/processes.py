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


def stop(proc: subprocess.Popen, timeout_s: float = 30.0) -> int:
    """SIGINT, then wait; kill if it does not end. Returns the exit status."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def wait_for_line(log: Path, text: str, timeout_s: float, proc: subprocess.Popen) -> None:
    """Wait until ``text`` appears in a node's log; RuntimeError naming the log otherwise."""
    import time
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if log.exists() and text in log.read_text():
            return
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    raise RuntimeError(f'{log.name}: no "{text}" within {timeout_s:g} s, see {log}')


def closed_loop(model: Path, out_dir: Path, name: str, env: dict, seconds: float,
                start_right: list, planner_params: dict, mock_params: dict | None = None) -> Path:
    """mock_baxter (servo, winding world) and the planner, recorded by the recorder:
    joint states, band polygons and commands into ``out_dir/name``; returns the bag."""
    import time
    logs = {n: out_dir / f'{name}_{n}.log' for n in ('recorder', 'mock', 'planner')}
    recorder = start_node('recorder', {
        'output_dir': str(out_dir), 'bag_name': name,
        'topics': ['/klwind/band', '/robot/limb/right/joint_command', '/klwind/planner/step',
                   '/klwind/gli', '/klwind/hand_distance', '/klwind/events']},
        logs['recorder'], env)
    mock = start_node('mock_baxter', {'mode': 'servo', 'initial_right': start_right,
                                      **(mock_params or {})}, logs['mock'], env)
    planner = None
    try:
        wait_for_line(logs['mock'], 'servo mode', 60, mock)
        planner = start_node('planner', {'model': str(model), **planner_params},
                             logs['planner'], env)
        wait_for_line(logs['planner'], 'policy solved', 120, planner)
        time.sleep(seconds)
    finally:
        codes = [stop(p) for p in (planner, mock) if p is not None] + [stop(recorder)]
    if codes[-1] != 0:
        raise RuntimeError(f'recorder failed, see {logs["recorder"]}')
    return out_dir / name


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
