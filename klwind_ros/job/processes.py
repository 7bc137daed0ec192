"""Run klwind_ros nodes as separate processes, as on a real robot (no launch system on PyPI)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from .. import topics


def node_env(domain_id: int | None = None, log_dir: Path | None = None) -> dict:
    """Environment for node processes: this source tree importable, a private ROS domain
    (not the one of a robot on the network) unless one is given, logs in ``log_dir``."""
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    env['ROS_DOMAIN_ID'] = str(domain_id if domain_id is not None else 150 + os.getpid() % 80)
    if log_dir is not None:
        env.setdefault('ROS_LOG_DIR', str(Path(log_dir).resolve()))
    repo = str(Path(__file__).resolve().parents[2])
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


def start_node(module: str, params: dict, log: Path, env: dict,
               namespace: str | None = None) -> subprocess.Popen:
    """``python -m klwind_ros.<module> --ros-args ...`` with its output in ``log`` (in
    ``namespace``, if given)."""
    remap = ['-r', f'__ns:={namespace}'] if namespace else []
    with open(log, 'w') as out:
        return subprocess.Popen([sys.executable, '-m', f'klwind_ros.{module}']
                                + ros_args(params) + remap, stdout=out,
                                stderr=subprocess.STDOUT, env=env)


def stop(proc: subprocess.Popen, timeout_s: float = 30.0) -> int:
    """SIGINT, then wait; kill if it does not end. Returns the exit status."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


class Watcher:
    """A node of the main job's own, in the nodes' ROS domain, that waits on the ROS graph
    and on topics (never on log lines): nodes are ready when their topics are there."""

    def __init__(self, env: dict) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        os.environ.setdefault('ROS_LOG_DIR', env.get('ROS_LOG_DIR', ''))
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node('klwind_pipeline_watcher', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> 'Watcher':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def wait(self, condition, timeout_s: float, what: str, procs=()) -> None:
        """Spin until ``condition()``; RuntimeError naming ``what`` after ``timeout_s`` or
        when one of ``procs`` (name -> (Popen, log)) has exited."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            for name, (proc, log) in dict(procs).items():
                if proc.poll() is not None:
                    raise RuntimeError(f'{name} exited ({proc.returncode}) while waiting for '
                                       f'{what}, see {log}')
            if time.monotonic() > deadline:
                raise RuntimeError(f'no {what} within {timeout_s:g} s')
            self.executor.spin_once(timeout_sec=0.05)

    def transition(self, node: str, label: str, timeout_s: float, procs=()) -> None:
        """Take the managed node ``node`` through the transition ``label`` ('configure',
        'activate', ...) with the standard lifecycle service ``/<node>/change_state``, as an
        operator does; RuntimeError if it refuses (its log says why)."""
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        client = self.node.create_client(ChangeState, f'/{node}/change_state')
        try:
            self.wait(client.service_is_ready, timeout_s, f'{node}/change_state service', procs)
            future = client.call_async(ChangeState.Request(transition=Transition(label=label)))
            self.wait(future.done, timeout_s, f'{node} {label} answer', procs)
        finally:
            self.node.destroy_client(client)
        if not future.result().success:
            logs = ', '.join(str(log) for name, (_, log) in dict(procs).items() if name == node)
            raise RuntimeError(f'{node} refused to {label}, see {logs or "its log"}')

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(end - time.monotonic(), 0.0)))

    def publishers(self, topic: str) -> int:
        return self.node.count_publishers(topic)

    def subscribers(self, topic: str) -> int:
        return self.node.count_subscribers(topic)

    def messages(self, msg_type, topic: str) -> list:
        """Messages on ``topic`` from now on, appended as they come (while spinning)."""
        got: list = []
        self.node.create_subscription(msg_type, topic, got.append, 100)
        return got


CLOSED_LOOP_TOPICS = tuple(topics.absolute(t) for t in (
    topics.BAND, topics.RIGHT_JOINT_COMMAND, topics.PLANNER_STEP, topics.GLI,
    topics.HAND_DISTANCE, topics.EVENTS, topics.TENSION, topics.OBJECT_COMPRESSION))
#: the band estimator's namespace in a closed loop that feeds the planner from it (the band
#: topics without one are mock_baxter's)
ESTIMATOR_NAMESPACE = '/estimator'
ESTIMATOR_BAND = topics.absolute(topics.BAND, ESTIMATOR_NAMESPACE)


def closed_loop(model: Path, out_dir: Path, name: str, env: dict, seconds: float,
                start_right: list, planner_params: dict, mock_params: dict | None = None,
                watcher: Watcher | None = None, estimator: bool = False) -> Path:
    """mock_baxter (servo, band world) and the planner, recorded by the recorder: joint
    states, band polygons, commands and the world's measures into ``out_dir/name``; the run
    lasts ``seconds`` from the planner's first command. With ``estimator`` the planner's GLI
    feedback is the ``band_estimator`` node's (in :data:`ESTIMATOR_NAMESPACE`, on mock_baxter's
    tool; its band recorded too), not mock_baxter's band. Returns the bag."""
    from std_msgs.msg import Int32
    own = watcher is None
    watcher = watcher or Watcher(env)
    logs = {n: out_dir / f'{name}_{n}.log'
            for n in ('recorder', 'mock', 'planner') + (('estimator',) if estimator else ())}
    procs = {}
    try:
        procs['recorder'] = (start_node('recorder', {
            'output_dir': str(out_dir), 'bag_name': name,
            'topics': list(CLOSED_LOOP_TOPICS) + ([ESTIMATOR_BAND] if estimator else [])},
            logs['recorder'], env), logs['recorder'])
        procs['mock_baxter'] = (start_node('mock_baxter', {
            'mode': 'servo', 'initial_right': start_right, **(mock_params or {})},
            logs['mock'], env), logs['mock'])
        joint_states, band = topics.JOINT_STATES, topics.absolute(topics.BAND)
        watcher.wait(lambda: (watcher.publishers(joint_states) >= 1
                              and watcher.publishers(band) >= 1
                              and watcher.subscribers(joint_states) >= 1
                              and watcher.subscribers(band) >= 1),
                     60, 'mock_baxter topics recorded by the recorder', procs)
        if estimator:
            physics_file = (mock_params or {}).get('physics_file')
            procs['band_estimator'] = (start_node(
                'band_estimator', {'physics_file': physics_file} if physics_file else {},
                logs['estimator'], env, ESTIMATOR_NAMESPACE), logs['estimator'])
            watcher.wait(lambda: (watcher.publishers(ESTIMATOR_BAND) >= 1
                                  and watcher.subscribers(ESTIMATOR_BAND) >= 1),
                         60, 'the band estimator\'s band recorded', procs)
            planner_params = {**planner_params, 'band_topic': ESTIMATOR_BAND}
        steps = watcher.messages(Int32, topics.absolute(topics.PLANNER_STEP))
        # the planner is brought up as an operator would: configured, then armed
        procs['planner'] = (start_node('planner', {'model': str(model), **planner_params,
                                                   'autostart': False},
                                       logs['planner'], env), logs['planner'])
        watcher.transition('planner', 'configure', 180, procs)
        watcher.transition('planner', 'activate', 30, procs)
        watcher.wait(lambda: bool(steps), 180, 'first planner command', procs)
        watcher.spin_for(seconds)
    finally:
        codes = {n: stop(p) for n, (p, _) in reversed(list(procs.items()))}
        if own:
            watcher.close()
    if codes.get('recorder') != 0:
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
