"""mock_baxter's replay mode: a bag's joint states at their recorded timing."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.duration import Duration

from ..core.band.world import BandClock
from ..core.robot.joints import LEFT_ARM, RIGHT_ARM, JointStateMerger
from ..data import bagio
from .nodeutil import ConfigError, StopNode, declare

REPLAY_TICK_S = 0.001


class Replay:
    """Publishes a bag's joint states on the node's joint-state topic; the band world (if
    any) follows the bag's own timeline, so its samples do not depend on the timing."""

    def __init__(self, node) -> None:
        self.node = node
        bag = declare(node, 'bag', '', 'Replay: bag directory or .mcap file to publish.')
        self.rate_factor = declare(node, 'rate_factor', 1.0,
                                   'Replay: speed-up factor of the recorded timing.',
                                   float_range=(1e-3, 100.0))
        self.loop = declare(node, 'loop', False, 'Replay: start again at the end of the bag.')
        self.restamp = declare(node, 'restamp', True,
                               'Replay: stamp messages with the current time (false: keep '
                               'the bag\'s header stamps).')
        self.wait_for = declare(node, 'wait_for_subscribers', 0,
                                'Replay: start once this many subscribers are matched (on the '
                                'joint states and on each of wait_for_topics).',
                                int_range=(0, 1000))
        self.wait_topics = [t for t in declare(
            node, 'wait_for_topics', [''], 'Replay: more published topics to wait for, e.g. '
            "['/klwind/band'].") if t]
        self.exit_when_done = declare(node, 'exit_when_done', False,
                                      'Replay: exit once the bag has been published and acked.')
        if not bag:
            raise ConfigError('parameter bag: required in replay mode')
        topic = node.joint_states.topic_name
        try:
            msgs = list(bagio.iter_messages(Path(bag), [topic]))
        except bagio.BagError as exc:
            raise ConfigError(f'parameter bag: {exc}') from None
        if not msgs:
            raise ConfigError(f'parameter bag: {bag}: no {topic} messages')
        t0 = msgs[0].log_time_ns
        self.bag_ns = [m.log_time_ns - t0 for m in msgs]
        self.offsets_s = np.array(self.bag_ns) * 1e-9 / self.rate_factor
        self.frames = [(list(m.msg.name), m.msg.position.tolist(), m.msg.velocity.tolist(),
                        m.msg.effort.tolist(), m.raw) for m in msgs]
        self.stamps = [Time(sec=m.msg.header.stamp.sec, nanosec=m.msg.header.stamp.nanosec)
                       for m in msgs]
        self.merger = JointStateMerger()
        self.band_clock = BandClock(node.band_period_s)
        self.loop_offset_ns = 0           # bag time of earlier loops: world time never goes back
        self.next = 0
        self.start = None
        self.published = 0
        node.get_logger().info(
            f'replaying {len(msgs)} messages ({self.offsets_s[-1]:.2f} s at rate factor '
            f'{self.rate_factor:g}) from {bag} on {topic}')
        self.timer = node.create_timer(REPLAY_TICK_S, self.on_replay_tick)

    def ready(self) -> bool:
        return all(p.get_subscription_count() >= self.wait_for for p in self.node.publishers_all
                   if p is self.node.joint_states or p.topic_name in self.wait_topics)

    def on_replay_tick(self) -> None:
        node = self.node
        now = time.monotonic()
        if self.start is None:
            if not self.ready():
                return
            self.start = now
            node.get_logger().info('replay started')
        elapsed = now - self.start
        while self.next < len(self.frames) and self.offsets_s[self.next] <= elapsed:
            names, position, velocity, effort, raw = self.frames[self.next]
            if self.restamp:
                stamp = node.get_clock().now().to_msg()
                node.publish_joint_state(names, position, velocity, effort, stamp)
            else:           # the bag's own bytes, as `ros2 bag play` does
                stamp = self.stamps[self.next]
                node.joint_states.publish(raw)
            if node.world_topics is not None:
                self.merger.update(names, position)
                t_bag_ns = self.bag_ns[self.next] + self.loop_offset_ns
                if self.merger.has(RIGHT_ARM + LEFT_ARM) and self.band_clock.due(t_bag_ns):
                    node.world_topics.update(self.merger.positions(RIGHT_ARM),
                                             self.merger.positions(LEFT_ARM), t_bag_ns * 1e-9,
                                             stamp)
            self.next += 1
            self.published += 1
        if self.next == len(self.frames):
            if self.loop:
                self.loop_offset_ns += self.bag_ns[-1] + int(REPLAY_TICK_S * 1e9)
                self.next, self.start = 0, now
                return
            self.timer.cancel()
            node.get_logger().info(f'replay finished: {self.published} messages published')
            if self.exit_when_done:
                for pub in node.publishers_all:
                    pub.wait_for_all_acked(Duration(seconds=5.0))
                raise StopNode(0)
