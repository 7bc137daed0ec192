"""mock_baxter's servo mode: a simulated right arm that follows position commands."""
from __future__ import annotations

import time

import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from .. import topics
from ..core.robot.arm import COMMAND_TIMEOUT_S, TIME_CONSTANT_S, Disturbance, SimulatedArm
from ..core.robot.joints import (
    BAXTER_JOINT_STATE_NAMES,
    LEFT_ARM,
    LEFT_GRIPPER,
    RIGHT_ARM,
    RIGHT_GRIPPER,
)
from ..files import load_poses
from .nodeutil import ConfigError, declare

GRIPPER_PERIOD_S = 0.1


class Servo:
    """The right arm as a :class:`SimulatedArm` on the node's wall clock; the left arm held.

    Publishes the real robot's 17 joint names in its (alphabetical) order at
    ``publish_rate_hz``, and the grippers as one-name messages at 10 Hz as the robot does.
    """

    def __init__(self, node) -> None:
        self.node = node
        poses = load_poses()
        rate = declare(node, 'publish_rate_hz', 100.0, 'Servo: joint-state rate, Hz.',
                       float_range=(1.0, 1000.0))
        q_right = declare(node, 'initial_right', list(poses['start_right']),
                          'Servo: initial right arm (s0 s1 e0 e1 w0 w1 w2), rad; default: '
                          'start_right of config/poses.yaml, the demonstrations\' start.')
        q_left = declare(node, 'initial_left', list(poses['left_hold']),
                         'Servo: left arm pose (held), rad; default: left_hold of '
                         'config/poses.yaml, holding the tool.')
        tau = declare(node, 'time_constant_s', TIME_CONSTANT_S, 'Servo: first-order lag, s.',
                      float_range=(1e-3, 10.0))
        vscale = declare(node, 'velocity_scale', 1.0,
                         'Servo: fraction of the URDF velocity limits used.',
                         float_range=(1e-3, 1.0))
        timeout = declare(node, 'command_timeout_s', COMMAND_TIMEOUT_S,
                          'Servo: hold when commands are older than this, s.',
                          float_range=(1e-3, 60.0))
        self.publish_grippers = declare(node, 'publish_grippers', True,
                                        'Servo: publish one-name gripper messages at 10 Hz.')
        command_topic = declare(node, 'command_topic', topics.RIGHT_JOINT_COMMAND,
                                'Servo: right-arm position commands (sensor_msgs/JointState).')
        disturbance = self._disturbance()
        for name, q in (('initial_right', q_right), ('initial_left', q_left)):
            if len(q) != 7 or not np.all(np.isfinite(q)):
                raise ConfigError(f'parameter {name}: expected 7 finite angles (rad), got {q}')
        if not node.kin.arm_limits('left').contains(np.asarray(q_left)):
            raise ConfigError(f'parameter initial_left: {q_left} is outside the URDF limits')
        self.arm = SimulatedArm(node.kin.arm_limits('right'), q_right, tau, vscale, timeout,
                                disturbance)
        self.q_left = np.asarray(q_left, dtype=float)
        index = {n: i for i, n in enumerate(BAXTER_JOINT_STATE_NAMES)}
        self.right_idx = [index[n] for n in RIGHT_ARM]
        self.left_idx = [index[n] for n in LEFT_ARM]
        self.t0 = time.monotonic()
        node.create_subscription(JointState, command_topic, self.on_command,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        # the band and the grippers every so many joint-state ticks: the timer's ticks jitter
        # around 1/rate, and a band checked against its period in clock time missed every
        # tick that came a little early (58 to 76 Hz of 100 asked, 2026-12-25)
        self.ticks = -1                      # the first tick is 0: a band with it
        self.band_every = max(1, round(rate * node.band_period_s))
        self.gripper_every = max(1, round(rate * GRIPPER_PERIOD_S))
        node.create_timer(1.0 / rate, self.on_publish_tick)
        node.get_logger().info(f'servo mode: {rate:g} Hz on {node.joint_states.topic_name}, '
                               f'commands on {command_topic}')

    def _disturbance(self) -> Disturbance:
        node = self.node
        noise = declare(node, 'position_noise_rad', 0.0,
                        'Servo: std of Gaussian noise on the published right-arm positions, '
                        'rad (sensor noise; 0: none).', float_range=(0.0, 0.1))
        seed = declare(node, 'noise_seed', 0, 'Servo: seed of the position noise.')
        latency = declare(node, 'command_latency_s', 0.0,
                          'Servo: commands take effect this much later, s.',
                          float_range=(0.0, 1.0))
        push_at = declare(node, 'push_at_s', 0.0, 'Servo: push the right arm this long after '
                          'the first command, s (0: no push).', float_range=(0.0, 3600.0))
        push = declare(node, 'push_rad', [0.0] * 7, 'Servo: the push, a step of the right-arm '
                       'joints (s0..w2), rad; the servo pulls the arm back toward the commands.')
        if len(push) != 7 or not np.all(np.isfinite(push)):
            raise ConfigError(f'parameter push_rad: expected 7 finite angles (rad), got {push}')
        duration = declare(node, 'push_duration_s', 0.0, 'Servo: the push moves the arm over '
                           'this long, s, on a smooth ramp (0: a jump).', float_range=(0.0, 2.0))
        # the ranges are the declared ones: Disturbance's own checks cannot fail here
        return Disturbance(noise, seed, latency, push_at if push_at > 0 else None, tuple(push),
                           duration)

    def now_s(self) -> float:
        return time.monotonic() - self.t0

    def on_command(self, msg: JointState) -> None:
        try:
            self.arm.command(self.now_s(), msg.name, msg.position)
        except ValueError as exc:
            self.node.get_logger().warning(f'command rejected: {exc}', throttle_duration_sec=1.0)

    def on_publish_tick(self) -> None:
        node, arm = self.node, self.arm
        t = self.now_s()
        self.ticks += 1
        for note in arm.advance(t):
            if note.kind == 'clamped':
                r = note.report
                node.get_logger().warning(
                    f'command clamped to URDF limits ({arm.clamped} so far): '
                    + ', '.join(f'{n} {a:.3f}->{b:.3f}' for n, a, b in
                                zip(r.joints, r.requested, r.clamped)),
                    throttle_duration_sec=1.0)
            elif note.kind == 'pushed':
                node.get_logger().info(f'pushed the right arm by '
                                       f'{list(arm.disturbance.push_rad)} rad')
            else:
                node.get_logger().info('commands stopped: holding position')
        measured, velocity = arm.measure()
        position = np.zeros(len(BAXTER_JOINT_STATE_NAMES))
        velocities = np.zeros_like(position)
        position[self.right_idx] = measured
        velocities[self.right_idx] = velocity
        position[self.left_idx] = self.q_left
        stamp = node.get_clock().now().to_msg()
        node.publish_joint_state(BAXTER_JOINT_STATE_NAMES, position, velocities,
                                 np.zeros_like(position), stamp)
        if node.world_topics is not None and self.ticks % self.band_every == 0:
            node.world_topics.update(arm.q, self.q_left, t, stamp)
        if self.publish_grippers and self.ticks % self.gripper_every == 0:
            for gripper in (LEFT_GRIPPER, RIGHT_GRIPPER):
                node.publish_joint_state(gripper, [0.0], [0.0], [0.0])
