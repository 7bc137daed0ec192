"""`colcon build` in a temporary workspace, then the `ros2 run klwind_ros <exe>` contract.

There is no ros2 CLI on PyPI; ``ros2 run PKG EXE ARGS`` resolves the package prefix through the
ament index and runs ``<prefix>/lib/PKG/EXE ARGS``, which is exactly what these tests do.
"""
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, command_listener, ros_args

EXECUTABLES = ('mock_baxter', 'recorder', 'bag_tool', 'trainer', 'planner', 'preflight',
               'band_estimator')


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp('ws')
    src = ws / 'src' / 'klwind_ros'
    src.mkdir(parents=True)
    for item in ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'config', 'bags',
                 'klwind_ros'):
        copy = shutil.copytree if (REPO / item).is_dir() else shutil.copy2
        copy(REPO / item, src / item)
    colcon = Path(sys.executable).parent / 'colcon'
    result = subprocess.run([str(colcon), 'build', '--packages-select', 'klwind_ros'],
                            cwd=ws, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    install = ws / 'install' / 'klwind_ros'
    site = next(install.glob('lib/python3*/site-packages'))
    env = dict(os.environ, AMENT_PREFIX_PATH=str(install), PYTHONPATH=str(site))
    return ws, install, env


def _prefix(env, cwd):
    code = "from ament_index_python import get_package_prefix as p; print(p('klwind_ros'))"
    out = subprocess.run([sys.executable, '-c', code], env=env, cwd=cwd, capture_output=True,
                         text=True, check=True)
    return Path(out.stdout.strip())


def test_build_installs_executables_index_and_config(workspace):
    ws, install, env = workspace
    for exe in EXECUTABLES:
        path = install / 'lib' / 'klwind_ros' / exe
        assert path.is_file() and os.access(path, os.X_OK), exe
    assert (install / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'klwind_ros'
            ).is_file()
    assert (install / 'share' / 'klwind_ros' / 'config' / 'mock_baxter.yaml').is_file()
    # the shipped demonstrations, from which the default model is trained
    assert len(list((install / 'share' / 'klwind_ros' / 'bags').glob('demo_*/*.mcap'))) == 10
    assert _prefix(env, ws) == install


def test_ros2_run_trainer_inspects_a_model(workspace, tmp_path):
    ws, install, env = workspace
    exe = _prefix(env, tmp_path) / 'lib' / 'klwind_ros' / 'trainer'
    demo = REPO / 'bags' / 'demo_00'
    out = tmp_path / 'm.npz'
    train = subprocess.run([str(exe), str(demo), '-o', str(out), '--states', '30',
                            '--iterations', '2', '--ros-args'], env=env, cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert train.returncode == 0, train.stderr
    shown = subprocess.run([str(exe), '--inspect', str(out)], env=env, cwd=tmp_path,
                           capture_output=True, text=True, timeout=60)
    assert shown.returncode == 0 and 'klwind_ros.model version 1' in shown.stdout


def test_ros2_run_contract_parameters_take_effect(workspace, tmp_path, rclpy_context):
    import rclpy
    from sensor_msgs.msg import JointState
    ws, install, env = workspace
    prefix = _prefix(env, tmp_path)
    exe = prefix / 'lib' / 'klwind_ros' / 'mock_baxter'

    bad = subprocess.run([str(exe)] + ros_args({'mode': 'bogus'}), env=env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "'bogus'" in bad.stderr

    params_file = prefix / 'share' / 'klwind_ros' / 'config' / 'mock_baxter.yaml'
    cmd = [str(exe), '--ros-args', '--params-file', str(params_file),
           '-p', 'joint_states_topic:=/colcon_check', '-p', 'publish_rate_hz:=20']
    proc = subprocess.Popen(cmd, env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    node = rclpy.create_node('colcon_contract_listener')
    got = []
    node.create_subscription(JointState, '/colcon_check', lambda m: got.append(m), 10)
    try:
        deadline = time.monotonic() + 30
        while (len([m for m in got if len(m.name) == 17]) < 3
               and time.monotonic() < deadline):
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        proc.terminate()
        out, _ = proc.communicate(timeout=10)
    assert len([m for m in got if len(m.name) == 17]) >= 3, out
    assert 'servo mode: 20 Hz on /colcon_check' in out
    # the node ran from the workspace, not from this source tree
    assert str(REPO) not in env['PYTHONPATH']


def test_design_card_line_as_typed(workspace, tmp_path, paper_model, rclpy_context):
    """`ros2 run klwind_ros planner --ros-args -p w_ref:=2.2` on an install, against
    `ros2 run klwind_ros mock_baxter`: no model given, so the default model (trained from the
    shipped demonstrations; the paper_model fixture built it through the same cache, as a
    first run would) serves, and the planner commands the mock."""
    import rclpy
    ws, install, env = workspace
    lib = _prefix(env, tmp_path) / 'lib' / 'klwind_ros'
    logs = {n: open(tmp_path / f'{n}.log', 'w') for n in ('mock', 'planner')}
    mock = subprocess.Popen([str(lib / 'mock_baxter')], env=env, cwd=tmp_path,
                            stdout=logs['mock'], stderr=subprocess.STDOUT)
    planner = subprocess.Popen([str(lib / 'planner'), '--ros-args', '-p', 'w_ref:=2.2'],
                               env=env, cwd=tmp_path, stdout=logs['planner'],
                               stderr=subprocess.STDOUT)
    node, got = command_listener('design_card_listener')
    try:
        deadline = time.monotonic() + 120
        while len(got) < 100 and time.monotonic() < deadline and planner.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        for proc in (planner, mock):
            proc.send_signal(2)
            proc.wait(20)
        for log in logs.values():
            log.close()
    text = (tmp_path / 'planner.log').read_text()
    assert len(got) >= 100, text
    assert 'using the default model' in text and str(paper_model) in text
    assert 'w_ref 2.20 is nearest the one-winding level' in text
    assert np.all(np.isfinite(np.array(got)))
