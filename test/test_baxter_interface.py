"""The planner's ``baxter`` command interface against a real baxter_core_msgs/JointCommand.

baxter_core_msgs is not on PyPI. ``test/baxter_core_msgs`` is an interface package with the
one message klwind_ros publishes, its definition as in the Baxter SDK; it is built here with
colcon (ament_cmake and the rosidl generators come from PyPI wheels, tools/requirements.txt).
The build needs CMake and a C compiler: without them the test is skipped and says so.
"""
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from klwind_ros.core.robot.joints import LEFT_ARM, RIGHT_ARM
from klwind_ros.data import bagio

from conftest import DEMOS, REPO, ros_args, train

PACKAGE = REPO / 'test' / 'baxter_core_msgs'
VENV = Path(sys.prefix)

LISTENER = '''
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from baxter_core_msgs.msg import JointCommand
rclpy.init()
node = rclpy.create_node('joint_command_listener')
got = []
node.create_subscription(JointCommand, '/robot/limb/right/joint_command', got.append,
                         QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
end = time.monotonic() + 60
while node.count_publishers('/robot/limb/right/joint_command') == 0 and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
print('matched', flush=True)
while len(got) < 30 and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
for m in got:
    print('CMD', m.mode, ','.join(m.names), ','.join(repr(v) for v in m.command), flush=True)
'''


@pytest.fixture(scope='module')
def built(tmp_path_factory):
    missing = [tool for tool in ('cmake', 'cc') if shutil.which(tool) is None]
    if missing:
        pytest.skip(f'building baxter_core_msgs needs {" and ".join(missing)}, not on this '
                    'machine')
    ws = tmp_path_factory.mktemp('baxter_ws')
    env = dict(os.environ, AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f'{VENV / "bin"}{os.pathsep}{os.environ["PATH"]}')
    result = subprocess.run(
        [str(VENV / 'bin' / 'colcon'), 'build', '--base-paths', str(PACKAGE),
         '--cmake-args', f'-DPython3_EXECUTABLE={sys.executable}', '-DBUILD_TESTING=OFF'],
        cwd=ws, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    install = ws / 'install' / 'baxter_core_msgs'
    site = next((install / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ,
               PYTHONPATH=os.pathsep.join([str(site), os.environ.get('PYTHONPATH', '')]),
               LD_LIBRARY_PATH=os.pathsep.join([str(install / 'lib'),
                                                os.environ.get('LD_LIBRARY_PATH', '')]),
               AMENT_PREFIX_PATH=os.pathsep.join([str(install), str(VENV)]))
    return env


def test_baxter_interface_publishes_position_mode_joint_commands(built, tmp_path,
                                                                 rclpy_context):
    import rclpy
    from sensor_msgs.msg import JointState
    model = train(tmp_path / 'm.npz', 150, 3, seed=2, demos=DEMOS[4:])
    listener = subprocess.Popen([sys.executable, '-c', LISTENER], env=built, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    planner_log = open(tmp_path / 'planner.log', 'w')
    planner = subprocess.Popen(
        [sys.executable, '-m', 'klwind_ros.planner']
        + ros_args({'model': str(model), 'command_interface': 'baxter', 'windings': 2}),
        env=built, stdout=planner_log, stderr=subprocess.STDOUT)
    node = rclpy.create_node('baxter_test_robot')
    pub = node.create_publisher(JointState, '/robot/joint_states', 10)
    right = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0]
    left = bagio.read_joint_states(DEMOS[0], LEFT_ARM).position[0]
    try:
        # joint states only once the listener has the planner's publisher: the first command
        # it then receives is the planner's first
        assert listener.stdout.readline().strip() == 'matched'
        deadline = time.monotonic() + 30          # and the planner has our joint states
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        # The listener sees the planner's writer before that writer has matched the listener
        # (discovery is not symmetric, and the writer's side cannot be observed from here);
        # commands published in between are not delivered. A grace period, not a sync.
        time.sleep(0.5)
        end = time.monotonic() + 60
        while listener.poll() is None and time.monotonic() < end:
            pub.publish(JointState(name=list(RIGHT_ARM + LEFT_ARM),
                                   position=[float(v) for v in (*right, *left)]))
            rclpy.spin_once(node, timeout_sec=0.01)
        out, _ = listener.communicate(timeout=30)
    finally:
        node.destroy_node()
        if listener.poll() is None:
            listener.kill()
        planner.terminate()
        planner.wait(30)
        planner_log.close()
    commands = [line.split(' ', 3) for line in out.splitlines() if line.startswith('CMD')]
    assert len(commands) >= 30, out + (tmp_path / 'planner.log').read_text()
    for _, mode, names, values in commands:
        assert mode == '1'                                            # POSITION_MODE
        assert names.split(',') == list(RIGHT_ARM)
        assert len(values.split(',')) == 7
    first = [float(v) for v in commands[0][3].split(',')]
    assert max(abs(a - b) for a, b in zip(first, right)) < 0.05       # from the measured pose
