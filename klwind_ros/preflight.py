"""preflight: is this robot (or the mock) ready for the planner? One table, exit 1 on a failure.

  ros2 run klwind_ros preflight --ros-args -p model:=model.npz [-p command_interface:=baxter]

Listens for ``listen_s`` after the first joint state, and until the band's first polygons
where it checks the band, or gives up after ``wait_s`` in all, and checks:
the joint states' rate, names and publishers' QoS; a subscriber on the command topic of the
interface's message type that can hear the planner (reliable, volatile); the right arm near
a state the model's demonstrations start in and the left arm at ``left_hold``
(config/poses.yaml) with the distances; the band polygons' rate, their stamps against the
nearest joint state (the planner pairs them within 5 ms) and their frame; the model's scene
against the scene file. It publishes nothing and moves nothing. Exit status 0 if every check
passes, 1 if one fails, 2 on bad parameters.
"""
from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PolygonStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from . import topics
from .core.band.scene import load_scene
from .core.robot.joints import RIGHT_ARM
from .data import model_file
from .files import config_path, load_poses
from .data.polygon_cdr import read_polygon_stamped
from .data.preflight import Heard, Verdict, Wanted, run_checks, start_states, table
from .ros.commands import INTERFACE_TYPES, INTERFACES
from .ros.nodeutil import ConfigError, StopNode, declare, node_help, run
from .planner import SENSOR_QOS


def _qos_names(qos) -> tuple[str, str]:
    return qos.reliability.name.lower(), qos.durability.name.lower()


class Preflight(Node):
    """Hears the robot's topics for a while, then prints the checks and stops."""

    def __init__(self) -> None:
        super().__init__('preflight')
        model_path = declare(self, 'model', '', 'The model the planner will run (.npz); '
                             'empty: the default model.')
        scene_file = declare(self, 'scene_file', '', 'Scene file (default: the package\'s '
                             'config/scene.yaml).')
        interface = declare(self, 'command_interface', 'joint_state',
                            f'The planner\'s command interface, one of {list(INTERFACES)}.')
        command_topic = declare(self, 'command_topic', '', 'Command topic (default per '
                                'interface).')
        self._joint_topic = declare(self, 'joint_states_topic', topics.JOINT_STATES,
                                    'Joint states of the robot.')
        band_topic = declare(self, 'band_topic', topics.absolute(topics.BAND),
                             'The band polygons the planner would use.')
        self._listen_s = declare(self, 'listen_s', 3.0, 'How long to listen after the first '
                                 'joint state, s.', float_range=(0.5, 600.0))
        self._wait_s = declare(self, 'wait_s', 20.0, 'How long to wait in all for the first '
                               'joint state and the band, s.', float_range=(0.5, 600.0))
        kw = {}
        for name, default, text in (
                ('min_joint_rate_hz', 50.0, 'Lowest joint-state rate accepted, Hz.'),
                ('start_tolerance_rad', 0.15, 'Largest joint error of the right arm to the '
                 'nearest start state of the model, rad.'),
                ('left_tolerance_rad', 0.05, 'Largest joint error of the left arm to '
                 'left_hold, rad.'),
                ('min_band_rate_hz', 10.0, 'Lowest band-polygon rate accepted, Hz.')):
            kw[name] = declare(self, name, default, text, float_range=(0.0, 10000.0))
        kw['band'] = declare(self, 'band', True, 'Check the band topic (false: no band '
                             'sensor; the planner then runs without GLI feedback).')
        kw['band_frame_id'] = declare(self, 'band_frame_id', 'base', 'The frame the band '
                                      'polygons must be in.')
        if interface not in INTERFACES:
            raise ConfigError(f'parameter command_interface: {interface!r} is not one of '
                              f'{list(INTERFACES)}')
        self._command_topic = command_topic or INTERFACES[interface]
        try:
            if model_path:
                model = model_file.load(model_path)
            else:
                from .data.default_model import default_model
                model, _ = default_model(log=self.get_logger().info)
        except ValueError as exc:
            raise ConfigError(f'parameter model: {exc}') from None
        try:
            scene = load_scene(scene_file or config_path('scene.yaml'))
        except (OSError, ValueError) as exc:
            raise ConfigError(f'parameter scene_file: {exc}') from None
        self._wanted = Wanted(INTERFACE_TYPES[interface], start_states(model),
                              np.asarray(load_poses()['left_hold'], dtype=float),
                              model.header['scene'], scene, **kw)
        self.heard = Heard()
        self.create_subscription(JointState, self._joint_topic, self._on_joint_state,
                                 SENSOR_QOS)
        self.create_subscription(PolygonStamped, band_topic, self._on_band, SENSOR_QOS,
                                 raw=True)
        self._started = time.monotonic()
        self._first = None
        self.create_timer(0.1, self._on_timer)
        self.get_logger().info(f'listening on {self._joint_topic} and {band_topic} '
                               f'(commands: {self._command_topic})')

    def _on_joint_state(self, msg: JointState) -> None:
        h = self.heard
        if len(msg.position) != len(msg.name):
            return
        for name, q in zip(msg.name, msg.position):
            h.joint_names.add(name)
            h.positions[name] = float(q)
        # the rate the planner sees: messages with the right arm (not the grippers' own)
        if not set(RIGHT_ARM) <= set(msg.name):
            return
        h.joint_receive_ns.append(time.monotonic_ns())
        h.joint_stamp_ns.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
        if self._first is None:
            self._first = time.monotonic()

    def _on_band(self, data: bytes) -> None:
        try:
            raw = read_polygon_stamped(data, max_vertices=0)
        except ValueError:
            return
        self.heard.band_receive_ns.append(time.monotonic_ns())
        self.heard.band_stamp_ns.append(raw.stamp_ns)
        self.heard.band_frames.add(raw.frame_id)

    def _on_timer(self) -> None:
        now = time.monotonic()
        if now - self._started < self._wait_s:
            # wait for conditions, not for a window: the first joint state, then listen_s,
            # and the band's first polygons too where it is checked (discovery of a second
            # topic can take seconds on a loaded host); wait_s bounds it all
            if self._first is None or now - self._first < self._listen_s:
                return
            band = self._wanted.band
            if band and len(self.heard.band_receive_ns) < 2:
                return
        h = self.heard
        h.joint_publishers = [(p.node_name, *_qos_names(p.qos_profile))
                              for p in self.get_publishers_info_by_topic(self._joint_topic)]
        h.command_subscribers = [(s.node_name, s.topic_type, *_qos_names(s.qos_profile))
                                 for s in self.get_subscriptions_info_by_topic(
                                     self._command_topic)]
        rows = run_checks(h, self._wanted)
        print(table(rows), flush=True)
        failed = [r.name for r in rows if r.verdict is Verdict.FAIL]
        print(f'preflight: {len(failed)} of {len(rows)} checks failed'
              + (f': {"; ".join(failed)}' if failed else ''), flush=True)
        raise StopNode(1 if failed else 0)


def main(args=None) -> int:
    return run(Preflight, args, help_text=node_help('preflight', __doc__))


if __name__ == '__main__':
    raise SystemExit(main())
