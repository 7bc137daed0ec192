"""band_estimator: the band and its GLI from the joint states alone, for GLI feedback on a real
Baxter (nothing on the robot measures the band).

For each joint state that carries both arms it counts the wraps from the right arm's motion
(a plunge: the object pointed at the tool and rolled, then levelled) and places a band polygon
for that count from the forward kinematics and the scene's object and tool
(:mod:`klwind_ros.core.band.estimator`, where the rule is written down). Out, stamped with the
joint state they come from, frame ``base``:

- ``klwind/band``: geometry_msgs/PolygonStamped, the placed band (closed);
- ``klwind/object``: geometry_msgs/PolygonStamped, the object's polyline;
- ``klwind/gli``: std_msgs/Float64, the GLI of the two (the planner computes the same from
  the polygon);
- ``klwind/winding``: std_msgs/Float64, the wraps counted (for every joint state);
- ``klwind/markers``: visualization_msgs/MarkerArray, for RViz.

It is a model, not a measurement: it cannot see a band that slips or is pulled off without an
arm motion that tells, nor a plunge that looked right and did not wind. While a plunge's
pointing is under way (the object pointed at the tool) it knows the band's shape least: there
it publishes no band and no GLI (the planner then does without GLI feedback), unless
``publish_while_pointing``; ``klwind/winding`` goes on. ``docs/estimator.md`` has how far off
it is, on the physics band. Setting ``start`` (also to its current value) starts the count
again.

On the mock the band topics are mock_baxter's: run the estimator in a namespace of its own
(``--ros-args -r __ns:=/estimator``) and give the planner ``-p
band_topic:=/estimator/klwind/band``.

Run: ``ros2 run klwind_ros band_estimator --ros-args --params-file config/band_estimator.yaml``.
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PolygonStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from visualization_msgs.msg import MarkerArray

from . import topics
from .core.band.estimator import BandEstimator, CounterSettings
from .core.band.gli import warm_up
from .core.band.physics import Start, load_physics
from .core.band.scene import load_scene
from .core.robot.joints import LEFT_ARM, RIGHT_ARM, JointStateMerger
from .core.robot.kinematics import BaxterKinematics
from .data.bagio import VERTEX_QUANTUM_M, polygon_stamped_cdr
from .files import config_path
from .ros.band_topics import FRAME_ID, scene_markers
from .ros.nodeutil import ConfigError, declare, node_help, run

STARTS = tuple(s.value for s in Start)
#: best effort: it hears the robot's joint states whether they are published reliably or not
SENSOR_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)


class BandEstimatorNode(Node):
    """Joint states in; the placed band, its GLI and the wrap count out."""

    def __init__(self, **node_options) -> None:
        super().__init__('band_estimator', **node_options)
        joint_topic = declare(self, 'joint_states_topic', topics.JOINT_STATES,
                              'Topic of the robot\'s sensor_msgs/JointState.')
        scene_file = declare(self, 'scene_file', '',
                             'Scene YAML: the object (radius, length, hook point) and its '
                             'physics: section; default the package config/scene.yaml.')
        physics_file = declare(self, 'physics_file', '',
                               'A YAML whose physics: section describes the tool (peg offset, '
                               'axis, fork width) and band; default the package '
                               'config/plunge.yaml (the fork the plunge winds on).')
        start = declare(self, 'start', Start.HOOKED.value,
                        f'The band when counting starts: one of {list(STARTS)}; setting it '
                        '(also to the same value) starts the count again.', read_only=False)
        counter = CounterSettings()
        try:
            counter = CounterSettings(*(
                declare(self, name, float(getattr(counter, name)), text, float_range=(1.0, 179.0))
                for name, text in (
                    ('point_deg', 'A pointing begins with the object\'s axis this close to its '
                                  'line to the tool, deg.'),
                    ('level_deg', 'It ends with the axis this far from that line, deg.'),
                    ('roll_deg', 'It adds a wrap if the object rolled this far about its axis, '
                                 'deg.'))))
        except ValueError as exc:
            raise ConfigError(f'parameter {exc}') from None
        vertices = declare(self, 'vertices', 120, 'Vertices of the published band polygon.',
                           int_range=(8, 500))
        self.publish_while_pointing = declare(
            self, 'publish_while_pointing', False,
            'Publish the band and GLI also while a plunge\'s pointing is under way (where the '
            'placed band is least like the real one).')
        scene = scene_file or config_path('scene.yaml')
        physics = physics_file or config_path('plunge.yaml')
        try:
            geom = load_scene(scene)
            settings = load_physics(scene, physics)
        except (OSError, ValueError) as exc:
            name = 'physics_file' if str(physics) in str(exc) else 'scene_file'
            raise ConfigError(f'parameter {name}: {exc}') from None
        self._check_start(start)
        # the polygon on the grid its float32 message holds exactly: the GLI published is then
        # the planner's of the polygon
        self.estimator = BandEstimator(geom, settings, counter, Start(start).turns, vertices,
                                       VERTEX_QUANTUM_M)
        self.kin = BaxterKinematics()
        self.merger = JointStateMerger()
        warm_up()           # the compiled GLI loaded now, not in the first joint state
        pub = self.create_publisher
        self._pub_band = pub(PolygonStamped, topics.BAND, 10)
        self._pub_object = pub(PolygonStamped, topics.OBJECT, 10)
        self._pub_gli = pub(Float64, topics.GLI, 10)
        self._pub_winding = pub(Float64, topics.WINDING, 10)
        self._pub_markers = pub(MarkerArray, topics.MARKERS, 10)
        self.create_subscription(JointState, joint_topic, self._on_joint_state, SENSOR_QOS)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f'counting from {start} ({self.estimator.wraps} wraps); {joint_topic} in, '
            f'{self.resolve_topic_name(topics.BAND)} out')

    @staticmethod
    def _check_start(value) -> None:
        if value not in STARTS:
            raise ConfigError(f'parameter start: {value!r} is not one of {list(STARTS)}')

    def _on_set_parameters(self, params) -> SetParametersResult:
        """A new ``start`` resets the count; a bad one is refused and changes nothing."""
        for p in params:
            if p.name != 'start':
                continue
            try:
                self._check_start(p.value)
            except ConfigError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            self.estimator.reset(Start(p.value).turns)
            self.get_logger().info(f'count reset: {p.value} ({self.estimator.wraps} wraps)')
        return SetParametersResult(successful=True)

    def _on_joint_state(self, msg: JointState) -> None:
        """Merge a joint state; one that carries both arms advances the count and publishes
        the band stamped with it (a gripper message only merges)."""
        position = list(msg.position)
        if not np.all(np.isfinite(position)):
            self.get_logger().warning('joint state with non-finite positions dropped',
                                      throttle_duration_sec=1.0)
            return
        try:
            updated = self.merger.update(list(msg.name), position)
        except ValueError as exc:
            self.get_logger().warning(f'joint state dropped: {exc}', throttle_duration_sec=1.0)
            return
        if not self.merger.has(RIGHT_ARM + LEFT_ARM) or not any(
                n in updated for n in RIGHT_ARM + LEFT_ARM):
            return
        right, left = self.kin.frame_poses(
            ('right_gripper', 'left_gripper'), right=self.merger.positions(RIGHT_ARM),
            left=self.merger.positions(LEFT_ARM))
        before = self.estimator.wraps
        estimate = self.estimator.update(right, left)
        self._pub_winding.publish(Float64(data=float(estimate.wraps)))
        if estimate.wraps != before:
            self.get_logger().info(f'a wrap counted: {estimate.wraps} (GLI {estimate.gli:.2f})')
        if estimate.pointing and not self.publish_while_pointing:
            return
        band, rod = estimate.band, estimate.object
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self._pub_band.publish(polygon_stamped_cdr(band, stamp_ns, FRAME_ID))
        self._pub_object.publish(polygon_stamped_cdr(rod, stamp_ns, FRAME_ID))
        self._pub_gli.publish(Float64(data=estimate.gli))
        self._pub_markers.publish(scene_markers(band, rod, msg.header.stamp))


def main(args=None) -> int:
    return run(BandEstimatorNode, args, help_text=node_help('band_estimator', __doc__))


if __name__ == '__main__':
    raise SystemExit(main())
