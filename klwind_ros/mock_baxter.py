"""mock_baxter: a stand-in for the Baxter robot's ROS interface.

Modes (parameter ``mode``), each a driver class of its own:

- ``replay`` (:class:`~klwind_ros.ros.mock_replay.Replay`): publishes the joint states of a
  bag on ``/robot/joint_states`` at the recorded timing (``rate_factor``, ``loop``),
  restamped with the current time.
- ``servo`` (:class:`~klwind_ros.ros.mock_servo.Servo`): the right arm follows position
  commands (``sensor_msgs/JointState`` names + positions on
  ``/robot/limb/right/joint_command``) as the core's :class:`SimulatedArm`, the same arm the
  core closed loop runs; the node publishes the real robot's 17 joint names in its order at
  ``publish_rate_hz`` and the grippers as separate one-name messages, as the real robot does.

In both modes a band world (``world``: ``kinematic``, the default; ``physics``, a MuJoCo
band; or ``none``) turns the arm motion into a band state and publishes it at ``band_rate_hz`` (see
:mod:`klwind_ros.ros.band_topics`): the band polygon beside the joint states, the GLI, the
hand distance, events and RViz markers. Replay with ``restamp: false`` keeps the bag's header
stamps, and the band messages then carry the stamp of the joint state they were computed
from, so a recording of the replay is reproducible bit for bit.

Run: ``ros2 run klwind_ros mock_baxter --ros-args --params-file config/mock_baxter.yaml``.
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from . import topics
from .core.band.physics import Resolution, load_physics
from .core.band.scene import load_scene
from .core.band.world import WorldKind, make_world
from .core.robot.kinematics import BaxterKinematics
from .files import config_path
from .ros.band_topics import WorldTopics
from .ros.nodeutil import ConfigError, declare, node_help, run

MODES = ('servo', 'replay')
WORLDS = tuple(k.value for k in WorldKind) + ('none',)
BAND_STARTS = ('hooked', 'wound1', 'wound2')
JOINT_STATES_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                              history=HistoryPolicy.KEEP_LAST)


class MockBaxter(Node):
    """Publishes Baxter-like joint states from a bag (replay) or a simulated arm (servo)."""

    def __init__(self, **node_options) -> None:
        super().__init__('mock_baxter', **node_options)
        mode = declare(self, 'mode', 'servo', f'Operating mode: one of {MODES}.')
        if mode not in MODES:
            raise ConfigError(f'parameter mode: {mode!r} is not one of {MODES}')
        topic = declare(self, 'joint_states_topic', topics.JOINT_STATES,
                        'Topic of the published sensor_msgs/JointState.')
        self.joint_states = self.create_publisher(JointState, topic, JOINT_STATES_QOS)
        self.kin = BaxterKinematics()
        self.world_topics = self._make_world()
        if mode == 'replay':
            from .ros.mock_replay import Replay
            self.driver = Replay(self)
        else:
            from .ros.mock_servo import Servo
            self.driver = Servo(self)

    def _make_world(self) -> WorldTopics | None:
        kind = declare(self, 'world', WorldKind.KINEMATIC.value,
                       f'Band world: one of {list(WORLDS)} (none: publish no band).')
        if kind not in WORLDS:
            raise ConfigError(f'parameter world: {kind!r} is not one of {list(WORLDS)}')
        scene_file = declare(self, 'scene_file', '',
                             'Scene geometry YAML (with its physics: section); default the '
                             'package config/scene.yaml.')
        physics_file = declare(self, 'physics_file', '',
                               'A YAML whose physics: section overrides the scene file\'s (the '
                               'plunge\'s world: the package config/plunge.yaml).')
        resolution = declare(self, 'band_resolution', '',
                             'The physics band\'s resolution as NODES@TIMESTEP_MS (80@0.5: 80 '
                             'nodes at 0.5 ms); empty: the scene and physics files\'.')
        start = declare(self, 'band_start', 'hooked', 'How the band starts: hooked, wound1 or '
                        'wound2 (wound once or twice; for tests).')
        if start not in BAND_STARTS:
            raise ConfigError(f'parameter band_start: {start!r} is not one of {BAND_STARTS}')
        self.band_period_s = 1.0 / declare(
            self, 'band_rate_hz', 100.0, 'Rate of the band polygon and GLI topics, Hz.',
            float_range=(1.0, 1000.0))
        if kind == 'none':
            return None
        path = scene_file or config_path('scene.yaml')
        try:
            geom = load_scene(path)
            physics = (load_physics(path, physics_file or None)
                       if kind == WorldKind.PHYSICS.value else None)
        except ValueError as exc:
            name = 'physics_file' if physics_file and physics_file in str(exc) else 'scene_file'
            raise ConfigError(f'parameter {name}: {exc}') from None
        try:
            if resolution and physics is not None:
                physics = Resolution.parse(resolution).apply(physics)
        except ValueError as exc:
            raise ConfigError(f'parameter band_resolution: {exc}') from None
        try:
            world = make_world(kind, geom, physics, start)
        except ValueError as exc:
            name = 'physics_file' if physics_file and physics_file in str(exc) else 'scene_file'
            raise ConfigError(f'parameter {name}: {exc}') from None
        # the world's compiled kernels loaded (or, on a fresh install, compiled) now, before
        # the first joint state, not in its first update
        if kind == WorldKind.PHYSICS.value:
            from .core.band.physics import warm_up
        else:
            from .core.band.gli import warm_up
        warm_up()
        return WorldTopics(self, world, self.kin)

    def publish_joint_state(self, names, position, velocity=(), effort=(), stamp=None) -> None:
        msg = JointState()
        msg.header.stamp = stamp if stamp is not None else self.get_clock().now().to_msg()
        msg.name = list(names)
        msg.position = list(position)
        msg.velocity = list(velocity)
        msg.effort = list(effort)
        self.joint_states.publish(msg)

    @property
    def publishers_all(self) -> list:
        """The joint-state publisher and the world's."""
        return [self.joint_states] + (self.world_topics.publishers if self.world_topics else [])


def main(args=None) -> int:
    return run(MockBaxter, args,
               help_text=node_help('mock_baxter', __doc__))


if __name__ == '__main__':
    raise SystemExit(main())
