"""recorder: writes /robot/joint_states (and extra topics) to rosbag2 MCAP bags.

Messages are recorded as they arrive on the wire (serialized CDR), never deserialized, into a
bag directory ``<output_dir>/<name>/`` with ``metadata.yaml`` and one ``.mcap`` file. The bag is
flushed every ``flush_period_s``, so a recorder killed with SIGKILL loses at most that much
(``bag_tool recover BAG`` turns the remains into a valid bag); SIGINT or SIGTERM close it cleanly.

Start and stop: the ``recording`` parameter, the services ``~/start`` and ``~/stop``
(std_srvs/srv/Trigger), or ``duration_s``. Each start opens a new bag; no bag is ever
overwritten.

``log_time: header`` makes a recording reproducible: every message is logged at its header
stamp (read from the serialized bytes), messages are written in stamp order after a reorder
window of ``reorder_window_s`` of stamp time, chunks close at multiples of ``flush_period_s``
of stamp time, and with ``wait_for_all_topics`` the topics enter the bag in the order given.
The same messages then give the same bag, byte for byte.
"""
from __future__ import annotations

import datetime
import importlib
import time
from pathlib import Path

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from .data import bagio
from .data.stamp_order import StampOrderWriter
from .ros.nodeutil import ConfigError, StopNode, declare, node_help, run

QOS_MODES = ('auto', 'reliable', 'best_effort')
LOG_TIMES = ('receive', 'header')
BAG_NAME_MAX = 200


def message_class(msgtype: str):
    """The Python class of a ROS 2 message type name such as ``sensor_msgs/msg/JointState``."""
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class Recorder(Node):
    """Records topics into rosbag2 MCAP bags without deserializing them."""

    def __init__(self) -> None:
        super().__init__('recorder')
        self.output_dir = Path(declare(self, 'output_dir', 'bags',
                                       'Folder in which bags are created.'))
        self.bag_name = declare(self, 'bag_name', '',
                                'Name of the bag directory; default klwind_<start time>.')
        if self.bag_name and (Path(self.bag_name).name != self.bag_name
                              or self.bag_name in ('.', '..')):
            raise ConfigError(f'parameter bag_name: {self.bag_name!r} must be a plain name: '
                              'the bag is created inside output_dir')
        # the bag's files add '_0.mcap' to the name; most file systems stop at 255 bytes
        if len(self.bag_name.encode()) > BAG_NAME_MAX:
            raise ConfigError(f'parameter bag_name: {len(self.bag_name.encode())} bytes long, '
                              f'more than {BAG_NAME_MAX}')
        joint_topic = declare(self, 'joint_states_topic', bagio.JOINT_STATES_TOPIC,
                              'Joint-state topic (always recorded).')
        extra = declare(self, 'topics', [''],
                        'Extra topics to record as well (their types are discovered).')
        self.qos_mode = declare(self, 'qos_reliability', 'auto',
                                f'Subscription reliability, one of {QOS_MODES}; auto matches '
                                'the publishers (a RELIABLE subscription hears no BEST_EFFORT '
                                'publisher).')
        if self.qos_mode not in QOS_MODES:
            raise ConfigError(f'parameter qos_reliability: {self.qos_mode!r} is not one of '
                              f'{QOS_MODES}')
        self.queue_depth = declare(self, 'queue_depth', 5000,
                                   'Subscription queue depth (messages).', int_range=(1, 100000))
        self.flush_period_s = declare(self, 'flush_period_s', 1.0,
                                      'Flush to disk at this period, s; bounds the loss on a '
                                      'kill.', float_range=(0.01, 60.0))
        self.duration_s = declare(self, 'duration_s', 0.0,
                                  'Stop and exit after recording this long, s, counted from '
                                  'the first message recorded (0: no limit).',
                                  float_range=(0.0, 1e6))
        poll_period_s = declare(self, 'poll_period_s', 0.01,
                                'Take queued messages at this period, s (batching them costs '
                                'far less CPU than a callback each).', float_range=(1e-4, 10.0))
        status_period_s = declare(self, 'status_period_s', 5.0,
                                  'Log message counts at this period, s.',
                                  float_range=(0.1, 3600.0))
        self.log_time = declare(self, 'log_time', 'receive',
                                f'Log time of a message, one of {LOG_TIMES}: its DDS receive '
                                'time, or its header stamp (reproducible recordings).')
        if self.log_time not in LOG_TIMES:
            raise ConfigError(f'parameter log_time: {self.log_time!r} is not one of {LOG_TIMES}')
        self.reorder_window_ns = int(1e9 * declare(
            self, 'reorder_window_s', 0.5, 'log_time header: stamp-time window for ordering, s.',
            float_range=(0.0, 60.0)))
        self.compression = declare(self, 'compression', 'none',
                                   f'MCAP chunk compression, one of {bagio.COMPRESSIONS}.')
        if self.compression not in bagio.COMPRESSIONS:
            raise ConfigError(f'parameter compression: {self.compression!r} is not one of '
                              f'{bagio.COMPRESSIONS}')
        self.wait_for_all_topics = declare(self, 'wait_for_all_topics', False,
                                           'Subscribe only once every topic has a publisher, '
                                           'and add them to the bag in the order given.')
        recording = declare(self, 'recording', True, 'Whether to record now (set to start/stop).',
                            read_only=False)
        self.topics = [joint_topic] + [t for t in extra if t and t != joint_topic]
        if self.output_dir.exists() and not self.output_dir.is_dir():
            raise ConfigError(f'parameter output_dir: {self.output_dir} is not a folder')
        if self.bag_name and (self.output_dir / self.bag_name).exists():
            raise ConfigError(f'parameter bag_name: {self.output_dir / self.bag_name} exists '
                              'already, not overwriting it')
        self.bag: bagio.BagWriter | None = None
        self.bags: list[Path] = []
        self._subs: dict[str, object] = {}
        self._types: dict[str, str] = {}
        self._first_at: float | None = None
        self._last_counts: dict[str, int] = {}
        self._ordered = StampOrderWriter(self.reorder_window_ns,
                                         int(self.flush_period_s * 1e9))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_service(Trigger, '~/start', self._on_start_service)
        self.create_service(Trigger, '~/stop', self._on_stop_service)
        # The subscriptions belong to a node that no executor spins: a timer takes what they
        # have queued in batches, which costs a fraction of rclpy's per-message wake-ups.
        self._reader_node = rclpy.create_node('recorder_readers', context=self.context,
                                              start_parameter_services=False)
        self.create_timer(poll_period_s, self._on_poll_tick)
        self.create_timer(0.1, self._on_discovery_tick)
        self.create_timer(self.flush_period_s, self._on_flush_tick)
        self.create_timer(status_period_s, self._on_status_tick)
        if recording:
            self.start()

    # start and stop -----------------------------------------------------------------------
    def _new_bag_path(self) -> Path:
        if self.bag_name and not self.bags:
            return self.output_dir / self.bag_name
        base = self.bag_name or datetime.datetime.now().strftime('klwind_%Y%m%d_%H%M%S')
        path, n = self.output_dir / base, 2
        while path.exists():
            path, n = self.output_dir / f'{base}_{n}', n + 1
        return path

    def start(self) -> bool:
        """Open a new bag and record into it; False if already recording."""
        if self.bag is not None:
            return False
        path = self._new_bag_path()
        try:
            self.bag = bagio.BagWriter(path, self.compression)
        except (bagio.BagError, OSError) as exc:
            raise ConfigError(f'parameter output_dir: cannot create bag: {exc}') from None
        for topic, msgtype in self._types.items():
            self.bag.add_topic(topic, msgtype)
        self.bags.append(path)
        self._first_at: float | None = None       # when this bag's first message came
        self._last_counts = {}
        self.get_logger().info(f'recording {", ".join(self.topics)} into {path}')
        return True

    def stop(self) -> bool:
        """Close the bag being written; False if not recording."""
        if self.bag is None:
            return False
        try:
            self._on_poll_tick()      # what is still queued belongs in this bag
        except StopNode:
            raise
        except Exception as exc:  # after a signal the context may be gone with its queues
            self.get_logger().debug(f'final take skipped: {exc}')
        self._guarded(lambda: self._write_pending(everything=True))
        bag = self.bag
        self._guarded(bag.close)
        self.bag = None
        counts = ', '.join(f'{t}: {n}' for t, n in bag.counts.items()) or 'no messages'
        self.get_logger().info(f'closed {bag.path} ({counts})')
        return True

    def _on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == 'recording':
                if not isinstance(p.value, bool):
                    return SetParametersResult(successful=False,
                                               reason='recording must be true or false')
                try:
                    self.start() if p.value else self.stop()
                except ConfigError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _set_recording(self, value: bool, response):
        result = self.set_parameters([Parameter('recording', value=value)])[0]
        response.success = result.successful
        response.message = result.reason or (
            f'recording into {self.bags[-1]}' if value else 'stopped')
        return response

    def _on_start_service(self, request, response):
        return self._set_recording(True, response)

    def _on_stop_service(self, request, response):
        return self._set_recording(False, response)

    # subscriptions -------------------------------------------------------------------------
    def _qos_for(self, topic: str) -> QoSProfile:
        reliability = ReliabilityPolicy.RELIABLE
        if self.qos_mode == 'best_effort':
            reliability = ReliabilityPolicy.BEST_EFFORT
        elif self.qos_mode == 'auto':
            infos = self.get_publishers_info_by_topic(topic)
            if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
                reliability = ReliabilityPolicy.BEST_EFFORT
        return QoSProfile(depth=self.queue_depth, history=HistoryPolicy.KEEP_LAST,
                          reliability=reliability, durability=DurabilityPolicy.VOLATILE)

    def _on_discovery_tick(self) -> None:
        if self.bag is not None and self.duration_s > 0:
            # from the first message, not from the bag's opening: on a loaded host discovery
            # takes seconds, and a short recording would otherwise close empty
            if self._first_at is None and any(self.bag.counts.values()):
                self._first_at = time.monotonic()
            if self._first_at is not None and \
                    time.monotonic() - self._first_at >= self.duration_s:
                self.stop()
                raise StopNode(0)
        missing = [t for t in self.topics if t not in self._subs]
        if not missing:
            return
        known = dict(self.get_topic_names_and_types())
        if self.wait_for_all_topics and not all(
                known.get(t) and self.get_publishers_info_by_topic(t) for t in self.topics):
            return
        for topic in missing:
            types = known.get(topic)
            if not types or not self.get_publishers_info_by_topic(topic):
                continue
            msgtype = types[0]
            try:
                cls = message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().error(f'{topic}: cannot import message type {msgtype}; '
                                        'not recorded', once=True)
                continue
            if msgtype not in bagio.typestore().types:
                self.get_logger().error(f'{topic}: message type {msgtype} is unknown to '
                                        'rosbags; not recorded', once=True)
                continue
            qos = self._qos_for(topic)
            self._types[topic] = msgtype
            if self.bag is not None:
                self.bag.add_topic(topic, msgtype)
            self._subs[topic] = self._reader_node.create_subscription(
                cls, topic, lambda _: None, qos, raw=True)
            self.get_logger().info(f'subscribed to {topic} ({msgtype}, '
                                   f'{qos.reliability.name.lower()})')

    def _on_poll_tick(self) -> None:
        self._guarded(self._take_and_write)

    def _take_and_write(self) -> None:
        by_header = self.log_time == 'header'
        for order, (topic, sub) in enumerate(self._subs.items()):
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    if self.bag is None:
                        continue
                    data, info = taken
                    receive_ns = info['received_timestamp'] or time.time_ns()
                    if by_header:
                        stamp = bagio.header_stamp_ns(data)
                        self._ordered.add(receive_ns if stamp is None else stamp, order,
                                          topic, data)
                    else:
                        self.bag.write_raw(topic, receive_ns, data)
        if by_header:
            self._write_pending()

    def _write_pending(self, everything: bool = False) -> None:
        if self.bag is not None:
            self._ordered.write_ready(self.bag, everything)

    def destroy_node(self) -> None:
        self._reader_node.destroy_node()
        super().destroy_node()

    # periodic work -------------------------------------------------------------------------
    def _on_flush_tick(self) -> None:
        if self.bag is None or self.log_time == 'header':   # header: by stamp time instead
            return
        self._guarded(self.bag.flush)

    def _guarded(self, work) -> None:
        """Run ``work`` (it writes to the bag); a write that fails (a full disk, a vanished
        folder) ends the recording with one line and exit status 1, keeping what is on disk
        recoverable."""
        try:
            work()
        except OSError as exc:
            bag, self.bag = self.bag, None
            path = bag.path if bag is not None else self.output_dir
            if bag is not None:
                try:
                    bag.close()
                except Exception:           # noqa: BLE001 (the disk is full: best effort)
                    pass
            self.get_logger().error(
                f'recording stopped: {path}: cannot write ({exc.strerror or exc}); what is on '
                f'disk can be saved with: bag_tool recover {path}')
            raise StopNode(1) from None

    def _on_status_tick(self) -> None:
        if self.bag is None:
            return
        parts = []
        for topic, n in self.bag.counts.items():
            parts.append(f'{topic}: {n} (+{n - self._last_counts.get(topic, 0)})')
        self._last_counts = dict(self.bag.counts)
        self.get_logger().info('recorded ' + (', '.join(parts) or 'nothing yet'))


def main(args=None) -> int:
    return run(Recorder, args, on_exit=lambda node: node.stop(),
               help_text=node_help('recorder', __doc__))


if __name__ == '__main__':
    raise SystemExit(main())
