"""Shared fixtures: a private ROS domain and log folder, nodes as subprocesses, source bags."""
from __future__ import annotations

import atexit
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]

# Before rclpy is imported anywhere: a domain of our own so parallel runs on one machine and
# other ROS processes do not hear each other, and logs in a temporary folder, not ~/.ros.
# Under pytest-xdist (setup.cfg runs two workers) each worker is a process of its own and gets
# a domain of its own: the run's id picks a block of domains, the worker its place in it.
# Both ranges lie apart from job.processes.node_env's private default (150 to 229), which the
# code under test takes when a test runs the demos CLI in-process or the main job as a
# subprocess: with overlapping ranges one worker's job now and then shared the other worker's
# domain and each heard the other's joint states (a CI run of 2026-12-18).
_WORKER = os.environ.get('PYTEST_XDIST_WORKER')
if _WORKER:
    _RUN = zlib.crc32(os.environ.get('PYTEST_XDIST_TESTRUNUID', '').encode())
    os.environ['ROS_DOMAIN_ID'] = str(30 + (_RUN % 10) * 6 + int(_WORKER[2:]) % 6)
elif os.environ.get('KLWIND_TEST_ROS_DOMAIN'):      # test_mutants' runs side by side
    os.environ['ROS_DOMAIN_ID'] = os.environ['KLWIND_TEST_ROS_DOMAIN']
else:
    os.environ['ROS_DOMAIN_ID'] = str(90 + os.getpid() % 60)


def _private_dir(name: str, prefix: str) -> None:
    """Point `name` at a fresh folder unless it is set; removed when this process exits.

    Created by the first process that imports this file (the xdist controller) and inherited
    by the workers, so that a run leaves nothing behind in the temporary folder.
    """
    if name not in os.environ:
        os.environ[name] = tempfile.mkdtemp(prefix=prefix)
        atexit.register(shutil.rmtree, os.environ[name], ignore_errors=True)


_private_dir('ROS_LOG_DIR', 'klwind_roslog_')
# The default model's cache: fresh for each run, as on a fresh install (the first use builds it)
_private_dir('KLWIND_CACHE_DIR', 'klwind_cache_')
os.environ['PYTHONPATH'] = os.pathsep.join(
    [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p])
os.environ['PYTHONUNBUFFERED'] = '1'
# offscreen MuJoCo rendering without a display (read when mujoco is first imported)
os.environ.setdefault('MUJOCO_GL', 'egl')


def ros_args(params: dict) -> list[str]:
    """``--ros-args -p k:=v ...`` for a dict of parameters."""
    out = ['--ros-args']
    for key, value in params.items():
        if isinstance(value, bool):
            value = 'true' if value else 'false'
        elif isinstance(value, (list, tuple)):
            value = '[' + ','.join(repr(v) if isinstance(v, str) else str(v)
                                   for v in value) + ']'
        out += ['-p', f'{key}:={value}']
    return out


class NodeProcess:
    """A klwind_ros node run as ``python -m klwind_ros.<module> --ros-args ...``."""

    def __init__(self, module: str, params: dict, log_dir: Path, exe: list[str] | None = None):
        self.log_path = log_dir / f'{module}_{time.monotonic_ns()}.log'
        self._log = open(self.log_path, 'w')
        cmd = (exe or [sys.executable, '-m', f'klwind_ros.{module}']) + ros_args(params)
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     cwd=log_dir)

    def wait(self, timeout: float = 30.0) -> int:
        try:
            return self.proc.wait(timeout)
        finally:
            self._log.flush()

    def signal(self, sig: int) -> None:
        self.proc.send_signal(sig)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()

    @property
    def output(self) -> str:
        self._log.flush()
        return self.log_path.read_text()

    def wait_for_output(self, text: str, timeout: float = 20.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output:
                return True
            if self.proc.poll() is not None:
                return text in self.output
            time.sleep(0.05)
        return False


@pytest.fixture
def nodes(tmp_path):
    """Start nodes with ``nodes('mock_baxter', {...})``; all are stopped after the test."""
    started: list[NodeProcess] = []

    def start(module: str, params: dict, exe: list[str] | None = None) -> NodeProcess:
        node = NodeProcess(module, params, tmp_path, exe)
        started.append(node)
        return node

    yield start
    for node in started:
        node.stop()


def run_node(module: str, params: dict, cwd: Path, timeout: float = 30.0):
    """Run a node to completion and return the CompletedProcess (stdout and stderr apart)."""
    return subprocess.run([sys.executable, '-m', f'klwind_ros.{module}'] + ros_args(params),
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


def make_source_bag(path: Path, n: int = 1000, rate_hz: float = 1000.0, seed: int = 0):
    """A bag of ``n`` 17-name joint states at ``rate_hz`` with random positions in the limits.

    Returns the positions written, shape (n, 17), in the real robot's name order.
    """
    from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES
    from klwind_ros.data import bagio
    rng = np.random.default_rng(seed)
    t_ns = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) * round(1e9 / rate_hz)
    position = rng.uniform(-0.05, 1.0, size=(n, len(BAXTER_JOINT_STATE_NAMES)))
    bagio.write_joint_states(path, t_ns, BAXTER_JOINT_STATE_NAMES, position,
                             np.zeros_like(position))
    return position


DEMOS = sorted((REPO / 'bags').glob('demo_*'))


def train(path, states, iterations, seed=0, demos=DEMOS):
    """Train with the trainer CLI; returns the model path."""
    result = subprocess.run([sys.executable, '-m', 'klwind_ros.trainer', *map(str, demos),
                             '-o', str(path), '--states', str(states), '--iterations',
                             str(iterations), '--seed', str(seed)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return path


@pytest.fixture(scope='session')
def paper_model():
    """The paper's model: K = 2000 states from the ten shipped demonstrations (about 1 min),
    which is the default model (the trainer's defaults on the shipped demonstrations): built
    here through the default model's cache, so the planner started without a model finds it."""
    from klwind_ros.data.default_model import default_model
    model, path = default_model(log=lambda line: None)
    assert model.header['parameters']['states_requested'] == 2000
    return path


@pytest.fixture(scope='session')
def rclpy_context():
    """rclpy initialised once for in-process test nodes."""
    import rclpy
    rclpy.init()
    yield
    rclpy.try_shutdown()


@pytest.fixture(scope='session')
def small_model(tmp_path_factory):
    """A small model (150 states, 3 EM iterations) for tests of mechanics, not of results."""
    return train(tmp_path_factory.mktemp('small') / 'small.npz', 150, 3)


def command_listener(name: str, depth: int = 100):
    """An rclpy node that keeps every right-arm command (JointState positions) it hears on
    /robot/limb/right/joint_command: returns (node, list of arrays)."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    node = rclpy.create_node(name)
    got: list = []
    node.create_subscription(JointState, '/robot/limb/right/joint_command',
                             lambda m: got.append(np.array(m.position)),
                             QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE))
    return node, got
