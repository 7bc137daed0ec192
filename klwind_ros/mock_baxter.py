"""mock_baxter: a stand-in for the Baxter robot's ROS interface.

Modes (parameter ``mode``):

- ``replay``: publishes the joint states of a bag on ``/robot/joint_states`` at the recorded
  timing (``rate_factor``, ``loop``), restamped with the current time.
- ``servo``: starts at a configured pose and follows right-arm position commands
  (``sensor_msgs/JointState`` names + positions on ``/robot/limb/right/joint_command``) with a
  first-order lag, within the URDF velocity and position limits; publishes the real robot's
  17 joint names in its order at ``publish_rate_hz`` and the grippers as separate one-name
  messages, as the real robot does. Commands older than ``command_timeout_s`` make it hold.

In both modes the winding world (``winding``, on by default) turns the arm motion into a band
state and publishes it at ``band_rate_hz`` (see :mod:`klwind_ros.winding_topics`): the band
polygon beside the joint states, the GLI, the hand distance, the winding progress, events and
RViz markers. Replay with ``restamp: false`` keeps the bag's header stamps, and the band
messages then carry the stamp of the joint state they were computed from, so a recording of
the replay is reproducible bit for bit.

Run: ``ros2 run klwind_ros mock_baxter --ros-args --params-file config/mock_baxter.yaml``.
"""
from __future__ import annotations

import time
from collections import deque
from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from . import bagio
from .core.joints import (BAXTER_JOINT_STATE_NAMES, LEFT_ARM, LEFT_GRIPPER, RIGHT_ARM,
                          RIGHT_GRIPPER, JointStateMerger)
from .core.kinematics import BaxterKinematics
from .core.scene import load_scene
from .core.servo import ArmServo
from .core.teacher import LEFT_HOLD, START_RIGHT
from .nodeutil import ConfigError, StopNode, config_path, declare, run
from .winding_topics import WindingTopics

MODES = ('servo', 'replay')
JOINT_STATES_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                              history=HistoryPolicy.KEEP_LAST)
REPLAY_TICK_S = 0.001
GRIPPER_PERIOD_S = 0.1


class MockBaxter(Node):
    """Publishes Baxter-like joint states from a bag (replay) or a servoed arm (servo)."""

    def __init__(self) -> None:
        super().__init__('mock_baxter')
        self.mode = declare(self, 'mode', 'servo', f'Operating mode: one of {MODES}.')
        if self.mode not in MODES:
            raise ConfigError(f'parameter mode: {self.mode!r} is not one of {MODES}')
        topic = declare(self, 'joint_states_topic', bagio.JOINT_STATES_TOPIC,
                        'Topic of the published sensor_msgs/JointState.')
        self._pub = self.create_publisher(JointState, topic, JOINT_STATES_QOS)
        self.kin = BaxterKinematics()
        self.winding = None
        if declare(self, 'winding', True, 'Run the winding world and publish the band.'):
            scene_file = declare(self, 'scene_file', '',
                                 'Scene geometry YAML; default the package config/scene.yaml.')
            path = scene_file or str(config_path('scene.yaml'))
            try:
                geom = load_scene(path)
            except ValueError as exc:
                raise ConfigError(f'parameter scene_file: {exc}') from None
            self.winding = WindingTopics(self, geom, self.kin)
            self.band_period_s = 1.0 / declare(
                self, 'band_rate_hz', 100.0, 'Rate of the band polygon and GLI topics, Hz.',
                float_range=(1.0, 1000.0))
        if self.mode == 'replay':
            self._init_replay()
        else:
            self._init_servo()

    # replay ------------------------------------------------------------------------------
    def _init_replay(self) -> None:
        bag = declare(self, 'bag', '', 'Replay: bag directory or .mcap file to publish.')
        self.rate_factor = declare(self, 'rate_factor', 1.0,
                                   'Replay: speed-up factor of the recorded timing.',
                                   float_range=(1e-3, 100.0))
        self.loop = declare(self, 'loop', False, 'Replay: start again at the end of the bag.')
        self.restamp = declare(self, 'restamp', True,
                               'Replay: stamp messages with the current time (false: keep '
                               'the bag\'s header stamps).')
        self._wait_for = declare(self, 'wait_for_subscribers', 0,
                                 'Replay: start once this many subscribers are matched (on the '
                                 'joint states and on each of wait_for_topics).',
                                 int_range=(0, 1000))
        self._wait_topics = [t for t in declare(
            self, 'wait_for_topics', [''], 'Replay: more published topics to wait for, e.g. '
            "['/klwind/band'].") if t]
        self.exit_when_done = declare(self, 'exit_when_done', False,
                                      'Replay: exit once the bag has been published and acked.')
        if not bag:
            raise ConfigError('parameter bag: required in replay mode')
        topic = self._pub.topic_name
        try:
            msgs = list(bagio.iter_messages(Path(bag), [topic]))
        except bagio.BagError as exc:
            raise ConfigError(f'parameter bag: {exc}') from None
        if not msgs:
            raise ConfigError(f'parameter bag: {bag}: no {topic} messages')
        t0 = msgs[0].log_time_ns
        self._offsets_s = np.array([(m.log_time_ns - t0) * 1e-9 for m in msgs]) / self.rate_factor
        self._frames = [(list(m.msg.name), m.msg.position.tolist(), m.msg.velocity.tolist(),
                         m.msg.effort.tolist(), m.raw) for m in msgs]
        self._stamps = [Time(sec=m.msg.header.stamp.sec, nanosec=m.msg.header.stamp.nanosec)
                        for m in msgs]
        self._merger = JointStateMerger()
        self._next_band_s = 0.0
        self._next = 0
        self._start = None
        self.published = 0
        self.get_logger().info(
            f'replaying {len(msgs)} messages ({self._offsets_s[-1]:.2f} s at rate factor '
            f'{self.rate_factor:g}) from {bag} on {topic}')
        self._timer = self.create_timer(REPLAY_TICK_S, self._on_replay_tick)

    def _ready(self) -> bool:
        pubs = [self._pub] + (self.winding.publishers if self.winding is not None else [])
        return all(p.get_subscription_count() >= self._wait_for for p in pubs
                   if p is self._pub or p.topic_name in self._wait_topics)

    def _on_replay_tick(self) -> None:
        now = time.monotonic()
        if self._start is None:
            if not self._ready():
                return
            self._start = now
            self.get_logger().info('replay started')
        elapsed = now - self._start
        while self._next < len(self._frames) and self._offsets_s[self._next] <= elapsed:
            names, position, velocity, effort, raw = self._frames[self._next]
            if self.restamp:
                stamp = self.get_clock().now().to_msg()
                self._publish(names, position, velocity, effort, stamp)
            else:           # the bag's own bytes, as `ros2 bag play` does
                stamp = self._stamps[self._next]
                self._pub.publish(raw)
            if self.winding is not None:
                # on the bag's own timeline, so the band samples do not depend on timing
                self._merger.update(names, position)
                if (self._offsets_s[self._next] * self.rate_factor >= self._next_band_s
                        and self._merger.has(RIGHT_ARM + LEFT_ARM)):
                    self.winding.update(self._merger.positions(RIGHT_ARM),
                                        self._merger.positions(LEFT_ARM), stamp)
                    self._next_band_s += self.band_period_s
            self._next += 1
            self.published += 1
        if self._next == len(self._frames):
            if self.loop:
                self._next, self._start, self._next_band_s = 0, now, 0.0
                return
            self._timer.cancel()
            self.get_logger().info(f'replay finished: {self.published} messages published')
            if self.exit_when_done:
                for pub in [self._pub] + (self.winding.publishers if self.winding else []):
                    pub.wait_for_all_acked(Duration(seconds=5.0))
                raise StopNode(0)

    def _publish(self, names, position, velocity=(), effort=(), stamp=None) -> None:
        msg = JointState()
        msg.header.stamp = stamp if stamp is not None else self.get_clock().now().to_msg()
        msg.name = names
        msg.position = position
        msg.velocity = velocity
        msg.effort = effort
        self._pub.publish(msg)

    # servo -------------------------------------------------------------------------------
    def _init_servo(self) -> None:
        rate = declare(self, 'publish_rate_hz', 100.0, 'Servo: joint-state rate, Hz.',
                       float_range=(1.0, 1000.0))
        q_right = declare(self, 'initial_right', list(START_RIGHT),
                          'Servo: initial right arm (s0 s1 e0 e1 w0 w1 w2), rad; default: '
                          'the demonstrations\' start, rod pointing down at the tool.')
        q_left = declare(self, 'initial_left', list(LEFT_HOLD),
                         'Servo: left arm pose (held), rad; default: holding the tool.')
        tau = declare(self, 'time_constant_s', 0.05, 'Servo: first-order lag, s.',
                      float_range=(1e-3, 10.0))
        vscale = declare(self, 'velocity_scale', 1.0,
                         'Servo: fraction of the URDF velocity limits used.',
                         float_range=(1e-3, 1.0))
        self.command_timeout_s = declare(self, 'command_timeout_s', 0.2,
                                         'Servo: hold when commands are older than this, s.',
                                         float_range=(1e-3, 60.0))
        self.publish_grippers = declare(self, 'publish_grippers', True,
                                        'Servo: publish one-name gripper messages at 10 Hz.')
        command_topic = declare(self, 'command_topic', '/robot/limb/right/joint_command',
                                'Servo: right-arm position commands (sensor_msgs/JointState).')
        # disturbances, for robustness studies: all off by default
        self.noise_rad = declare(self, 'position_noise_rad', 0.0,
                                 'Servo: std of Gaussian noise on the published right-arm '
                                 'positions, rad (sensor noise; 0: none).',
                                 float_range=(0.0, 0.1))
        self._rng = np.random.default_rng(declare(self, 'noise_seed', 0,
                                                  'Servo: seed of the position noise.'))
        self.latency_s = declare(self, 'command_latency_s', 0.0,
                                 'Servo: commands take effect this much later, s.',
                                 float_range=(0.0, 1.0))
        self.push_at_s = declare(self, 'push_at_s', 0.0,
                                 'Servo: push the right arm this long after the first '
                                 'command, s (0: no push).', float_range=(0.0, 3600.0))
        self.push_rad = np.asarray(declare(self, 'push_rad', [0.0] * 7,
                                           'Servo: the push, a step of the right-arm joints '
                                           '(s0..w2), rad; the arm stays where pushed.'))
        if self.push_rad.shape != (7,) or not np.all(np.isfinite(self.push_rad)):
            raise ConfigError(f'parameter push_rad: expected 7 finite angles (rad), got '
                              f'{self.push_rad.tolist()}')
        self._pending = deque()
        self._first_command = None
        self.pushed = False
        for name, q in (('initial_right', q_right), ('initial_left', q_left)):
            if len(q) != 7 or not np.all(np.isfinite(q)):
                raise ConfigError(f'parameter {name}: expected 7 finite angles (rad), got {q}')
        self.servo = ArmServo(self.kin.arm_limits('right'), q_right, tau, vscale)
        left_limits = self.kin.arm_limits('left')
        if not left_limits.contains(np.asarray(q_left)):
            raise ConfigError(f'parameter initial_left: {q_left} is outside the URDF limits')
        self.q_left = np.asarray(q_left, dtype=float)
        self._index = {n: i for i, n in enumerate(BAXTER_JOINT_STATE_NAMES)}
        self._right_idx = [self._index[n] for n in RIGHT_ARM]
        self._left_idx = [self._index[n] for n in LEFT_ARM]
        self.clamped_commands = 0
        self.rejected_commands = 0
        self._last_command = None
        self._holding = True
        self._last_tick = None
        self._last_gripper = 0.0
        self._last_band = -np.inf
        self.create_subscription(JointState, command_topic, self._on_command,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_timer(1.0 / rate, self._on_publish_tick)
        self.get_logger().info(f'servo mode: {rate:g} Hz on {self._pub.topic_name}, '
                               f'commands on {command_topic}')

    def _on_command(self, msg: JointState) -> None:
        if self.latency_s > 0:
            self._pending.append((time.monotonic() + self.latency_s, msg))
            return
        self._apply_command(msg)

    def _apply_command(self, msg: JointState) -> None:
        try:
            report = self.servo.set_target(list(msg.name), list(msg.position))
        except ValueError as exc:
            self.rejected_commands += 1
            self.get_logger().warning(f'command rejected: {exc}', throttle_duration_sec=1.0)
            return
        self._last_command = time.monotonic()
        if self._first_command is None:
            self._first_command = self._last_command
        self._holding = False
        if report is not None:
            self.clamped_commands += 1
            self.get_logger().warning(
                f'command clamped to URDF limits ({self.clamped_commands} so far): '
                + ', '.join(f'{n} {r:.3f}->{c:.3f}' for n, r, c in
                            zip(report.joints, report.requested, report.clamped)),
                throttle_duration_sec=1.0)

    def _on_publish_tick(self) -> None:
        now = time.monotonic()
        dt = 0.0 if self._last_tick is None else min(now - self._last_tick, 0.1)
        self._last_tick = now
        while self._pending and self._pending[0][0] <= now:
            self._apply_command(self._pending.popleft()[1])
        if (self.push_at_s > 0 and not self.pushed and self._first_command is not None
                and now - self._first_command >= self.push_at_s):
            self.servo.displace(self.push_rad)
            self.pushed = True
            self.get_logger().info(f'pushed the right arm by {self.push_rad.tolist()} rad')
        if (not self._holding and self._last_command is not None
                and now - self._last_command > self.command_timeout_s):
            self.servo.hold()
            self._holding = True
            self.get_logger().info('commands stopped: holding position')
        q = self.servo.step(dt)
        position = np.zeros(len(BAXTER_JOINT_STATE_NAMES))
        velocity = np.zeros_like(position)
        position[self._right_idx] = q
        if self.noise_rad > 0:
            position[self._right_idx] += self._rng.normal(0.0, self.noise_rad, len(q))
        velocity[self._right_idx] = self.servo.velocity
        position[self._left_idx] = self.q_left
        stamp = self.get_clock().now().to_msg()
        self._publish(list(BAXTER_JOINT_STATE_NAMES), position.tolist(), velocity.tolist(),
                      [0.0] * len(position), stamp)
        if self.winding is not None and now - self._last_band >= self.band_period_s - 1e-6:
            self._last_band = now
            self.winding.update(q, self.q_left, stamp)
        if self.publish_grippers and now - self._last_gripper >= GRIPPER_PERIOD_S:
            self._last_gripper = now
            for gripper in (LEFT_GRIPPER, RIGHT_GRIPPER):
                self._publish(list(gripper), [0.0], [0.0], [0.0])


def main(args=None) -> int:
    return run(MockBaxter, args)


if __name__ == '__main__':
    raise SystemExit(main())
