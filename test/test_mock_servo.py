"""mock_baxter in servo mode over DDS: step response, limits, clamping, hold, split messages."""
import time

import numpy as np
import pytest

from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES, NEUTRAL_ARM, RIGHT_ARM
from klwind_ros.core.robot.kinematics import BaxterKinematics

SCALE = 0.5


class Client:
    """Subscribes to joint states and publishes commands, in this process."""

    def __init__(self):
        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        self.rclpy, self.JointState = rclpy, JointState
        self.node = rclpy.create_node('servo_test_client')
        self.main, self.grippers = [], []
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(JointState, '/robot/joint_states', self._on_joint_state, qos)
        self.pub = self.node.create_publisher(JointState, '/robot/limb/right/joint_command', 10)

    def _on_joint_state(self, msg):
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if len(msg.name) == 1:
            self.grippers.append(msg.name[0])
        else:
            self.main.append((stamp, list(msg.name), np.array(msg.position),
                              np.array(msg.velocity)))

    def spin_for(self, seconds, command=None, rate_hz=50.0):
        end = time.monotonic() + seconds
        next_cmd = time.monotonic()
        while time.monotonic() < end:
            if command is not None and time.monotonic() >= next_cmd:
                msg = self.JointState()
                msg.name, msg.position = list(command[0]), [float(v) for v in command[1]]
                self.pub.publish(msg)
                next_cmd += 1.0 / rate_hz
            self.rclpy.spin_once(self.node, timeout_sec=0.002)

    def right(self):
        idx = [BAXTER_JOINT_STATE_NAMES.index(n) for n in RIGHT_ARM]
        t = np.array([m[0] for m in self.main])
        q = np.array([m[2][idx] for m in self.main])
        return t, q, np.array([m[3][idx] for m in self.main])


def start_mock(nodes, params):
    """mock_baxter in servo mode at 200 Hz from NEUTRAL_ARM (plus ``params``) and a client
    that has heard its joint states."""
    mock = nodes('mock_baxter', {'mode': 'servo', 'publish_rate_hz': 200.0,
                                 'initial_right': list(NEUTRAL_ARM), **params})
    assert mock.wait_for_output('servo mode')
    client = Client()
    deadline = time.monotonic() + 20
    while not client.main and time.monotonic() < deadline:
        client.spin_for(0.1)
    assert client.main, 'no joint states from the mock'
    return mock, client


@pytest.fixture
def servo_run(nodes, rclpy_context):
    mock, client = start_mock(nodes, {'velocity_scale': SCALE, 'time_constant_s': 0.05,
                                      'command_timeout_s': 0.3})
    yield mock, client
    client.node.destroy_node()


def test_step_command_within_velocity_and_position_limits(servo_run):
    mock, client = servo_run
    limits = BaxterKinematics().arm_limits('right')
    target = np.array(NEUTRAL_ARM) + [0.6, 0.4, -0.8, 0.5, 1.5, -0.6, -1.8]
    client.main.clear()
    client.spin_for(4.0, (RIGHT_ARM, target))
    # at 200 Hz 4 s give about 800 states; on a loaded host (two test workers on two cores)
    # fewer arrive in the window, so keep commanding until 400 have, rather than count a window
    deadline = time.monotonic() + 20.0
    while len(client.main) <= 400 and time.monotonic() < deadline:
        client.spin_for(0.5, (RIGHT_ARM, target))
    t, q, v = client.right()
    assert len(t) > 400
    assert all(m[1] == list(BAXTER_JOINT_STATE_NAMES) for m in client.main)
    assert np.all(limits.contains(q))
    assert np.all(np.abs(v) <= SCALE * limits.velocity + 1e-9)
    dq, dt = np.abs(np.diff(q, axis=0)), np.diff(t)[:, None]
    assert np.all(dq <= SCALE * limits.velocity * (dt + 0.01))
    np.testing.assert_allclose(q[-1], target, atol=1e-3)
    np.testing.assert_allclose(q[0], NEUTRAL_ARM, atol=0.05)   # starts at the initial pose
    assert set(client.grippers) == {'l_gripper_l_finger_joint', 'r_gripper_l_finger_joint'}


def test_out_of_limit_command_is_clamped_and_logged(servo_run):
    mock, client = servo_run
    limits = BaxterKinematics().arm_limits('right')
    command = np.array(NEUTRAL_ARM)
    command[0] = 3.0                                  # s0 upper limit is 1.7017 rad
    command[3] = -1.0                                 # e1 lower limit is -0.05 rad
    client.main.clear()
    client.spin_for(4.5, (RIGHT_ARM, command))
    _, q, _ = client.right()
    assert np.all(limits.contains(q))
    assert q[-1, 0] == pytest.approx(limits.upper[0], abs=1e-6)
    assert q[-1, 3] == pytest.approx(limits.lower[3], abs=1e-6)
    assert mock.wait_for_output('command clamped to URDF limits', 5)
    assert 'right_s0 3.000->1.702' in mock.output


def test_holds_when_commands_stop(servo_run):
    mock, client = servo_run
    target = np.array(NEUTRAL_ARM)
    target[2] = 2.5                                   # e0: 3.3 s away at 0.75 rad/s
    client.spin_for(0.5, (RIGHT_ARM, target))
    client.main.clear()
    deadline = time.monotonic() + 15                  # no commands, 1.5 s of joint states
    while time.monotonic() < deadline:                # (a loaded host delivers them late)
        client.spin_for(0.1)
        if client.main and client.main[-1][0] - client.main[0][0] > 1.5:
            break
    t, q, _ = client.right()
    late = t > t[0] + 0.6                             # well after the 0.3 s timeout
    assert late.sum() > 10
    assert np.ptp(q[late, 2]) < 1e-9
    assert q[-1, 2] < 1.5
    assert 'holding position' in mock.output


def test_malformed_commands_are_rejected(servo_run):
    mock, client = servo_run
    client.spin_for(0.5, (['right_s0', 'left_s0'], [0.1, 0.1]))
    assert mock.wait_for_output('command rejected', 5)


def test_disturbances_noise_and_push(nodes, rclpy_context):
    """position_noise_rad adds noise of that size to the published positions; push_rad moves
    the arm push_at_s after the first command, and the servo pulls it back to the command."""
    push = [0.15, 0.0, 0.0, -0.10, 0.0, 0.0, 0.0]
    mock, client = start_mock(nodes, {'world': 'none', 'position_noise_rad': 0.004,
                                      'push_at_s': 1.0, 'push_rad': push})
    try:
        client.main.clear()
        client.spin_for(0.9, (RIGHT_ARM, NEUTRAL_ARM))
        _, q, _ = client.right()
        noise = q - np.array(NEUTRAL_ARM)
        assert np.std(noise) == pytest.approx(0.004, rel=0.2)
        assert abs(np.mean(noise)) < 0.001
        client.main.clear()
        client.spin_for(1.5, (RIGHT_ARM, NEUTRAL_ARM))
        _, q, _ = client.right()
        off = q - np.array(NEUTRAL_ARM)
        assert off[:, 0].max() > 0.12 and off[:, 3].min() < -0.08        # pushed
        assert np.abs(off[-20:]).max() < 0.02                             # and back
        assert mock.wait_for_output('pushed the right arm')
    finally:
        client.node.destroy_node()


def test_disturbance_command_latency(nodes, rclpy_context):
    """command_latency_s: the arm starts to move that much after the command is sent."""
    mock, client = start_mock(nodes, {'world': 'none', 'command_latency_s': 0.3})
    try:
        target = np.array(NEUTRAL_ARM) + [0.3, 0, 0, 0, 0, 0, 0]
        client.main.clear()
        sent = time.monotonic()
        moved = None
        while time.monotonic() - sent < 2.0 and moved is None:
            client.spin_for(0.01, (RIGHT_ARM, target))
            if client.main and abs(client.main[-1][2][
                    BAXTER_JOINT_STATE_NAMES.index('right_s0')] - NEUTRAL_ARM[0]) > 0.01:
                moved = time.monotonic() - sent
        assert moved is not None and 0.25 < moved < 0.6
    finally:
        client.node.destroy_node()
