"""A band world's topics, shared by the nodes that run a world (mock_baxter) or show one.

Topics (relative names, see :mod:`klwind_ros.topics`; frame ``base``, the robot base; m):

- ``klwind/band``: geometry_msgs/PolygonStamped, the band's contact polygon (closed),
  serialized with zeroed padding so that recordings of it are reproducible;
- ``klwind/object``: geometry_msgs/PolygonStamped, the object polyline (open, base to end);
- ``klwind/gli``, ``klwind/hand_distance``: std_msgs/Float64 (GLI, hand distance in m);
  ``klwind/winding`` (winding progress, turns), ``klwind/tension`` (N) and
  ``klwind/object_compression`` (the object's radial compression, m, where it has a soft
  section) where the world models them;
- ``klwind/events``: std_msgs/String, each event when it begins ('slack', 'crushed', ...);
- ``klwind/markers``: visualization_msgs/MarkerArray, band (blue) and object (red) as in the
  paper's Fig. 7, for RViz.
"""
from __future__ import annotations

import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PolygonStamped
from rclpy.node import Node
from std_msgs.msg import ColorRGBA, Float64, String
from visualization_msgs.msg import Marker, MarkerArray

from .. import topics
from ..core.band.physics import PhysicsDiverged
from ..core.band.world import BandState, BandWorld, advance
from ..core.robot.kinematics import BaxterKinematics
from ..data.bagio import VERTEX_QUANTUM_M, polygon_stamped_cdr
from .nodeutil import StopNode

FRAME_ID = 'base'
#: simulated seconds over which the world's speed is measured
REALTIME_WINDOW_S = 2.0


def polygon_points(msg: PolygonStamped) -> np.ndarray:
    """Vertices (n, 3) of a PolygonStamped."""
    return np.array([[p.x, p.y, p.z] for p in msg.polygon.points], dtype=float).reshape(-1, 3)


def scene_markers(band: np.ndarray, rod: np.ndarray, stamp: Time,
                  frame_id: str = FRAME_ID) -> MarkerArray:
    """Band (blue, closed line strip) and object (red, 1 cm thick line strip)."""
    out = MarkerArray()
    for ident, (points, closed, color, width) in enumerate((
            (band, True, ColorRGBA(r=0.1, g=0.3, b=1.0, a=1.0), 0.004),
            (rod, False, ColorRGBA(r=1.0, g=0.1, b=0.1, a=1.0), 0.01))):
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = frame_id
        m.ns = 'klwind'
        m.id = ident
        m.type = Marker.LINE_STRIP
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = width
        m.color = color
        pts = np.vstack([points, points[:1]]) if closed else points
        m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in pts]
        out.markers.append(m)
    return out


class WorldTopics:
    """Runs a band world (:class:`~klwind_ros.core.band.world.BandWorld`) on arm joint
    vectors and publishes its state."""

    def __init__(self, node: Node, world: BandWorld, kin: BaxterKinematics,
                 qos_depth: int = 1000) -> None:
        self.node = node
        self.kin = kin
        self.world = world
        self.events_seen: list[str] = []
        pub = node.create_publisher
        self._pub_band = pub(PolygonStamped, topics.BAND, qos_depth)
        self._pub_object = pub(PolygonStamped, topics.OBJECT, qos_depth)
        self._pub_gli = pub(Float64, topics.GLI, qos_depth)
        self._pub_hand = pub(Float64, topics.HAND_DISTANCE, qos_depth)
        self._pub_winding = pub(Float64, topics.WINDING, qos_depth)
        self._pub_tension = pub(Float64, topics.TENSION, qos_depth)
        self._pub_compression = pub(Float64, topics.OBJECT_COMPRESSION, qos_depth)
        self._pub_events = pub(String, topics.EVENTS, qos_depth)
        self._pub_markers = pub(MarkerArray, topics.MARKERS, qos_depth)
        self.publishers = [self._pub_band, self._pub_object, self._pub_gli, self._pub_hand,
                           self._pub_winding, self._pub_tension, self._pub_compression,
                           self._pub_events, self._pub_markers]
        # how fast the world runs against the time it simulates (a jammed physics band can
        # fall below real time, and the mock's joint states then come late)
        self._last_t_s: float | None = None
        self._compute_s = self._simulated_s = 0.0

    def _watch_speed(self, t_s: float, spent_s: float) -> None:
        """Say (throttled) when the world took longer to compute than the time it simulated,
        over each REALTIME_WINDOW_S of simulated time."""
        # the time the world simulated (a physics world's own clock: its updates are capped,
        # so a late one simulates less than the stream's time went on), else the stream's
        t_s = getattr(self.world, 'simulated_s', t_s)
        if self._last_t_s is not None:
            self._compute_s += spent_s
            self._simulated_s += max(t_s - self._last_t_s, 0.0)
        self._last_t_s = t_s
        if self._simulated_s < REALTIME_WINDOW_S:
            return
        factor = self._simulated_s / max(self._compute_s, 1e-9)
        if factor < 1.0:
            self.node.get_logger().warning(
                f'band world: {factor:.2f} times real time ({self._simulated_s:.1f} s simulated '
                f'in {self._compute_s:.1f} s): slower than real time, so the joint states and '
                'the band come late; a coarser physics resolution (nodes, timestep_s) runs '
                'faster', throttle_duration_sec=10.0)
        self._compute_s = self._simulated_s = 0.0

    def update(self, right: np.ndarray, left: np.ndarray, t_s: float,
               stamp: Time) -> BandState:
        """Advance the world to time ``t_s`` with the arm joints ``right``, ``left`` (7,),
        and publish its state stamped ``stamp``."""
        start = time.perf_counter()
        try:
            state = advance(self.world, self.kin, right, left, t_s)
        except PhysicsDiverged as exc:           # never publish what a broken world says
            self.node.get_logger().error(str(exc))
            raise StopNode(1) from None
        self._watch_speed(t_s, time.perf_counter() - start)
        stamp_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        # vertices on a 2^-13 m (0.12 mm) grid, finer than any contact measurement: the
        # float32 coordinates then compress well in recordings
        band = np.round(state.band / VERTEX_QUANTUM_M) * VERTEX_QUANTUM_M
        rod = np.round(state.rod / VERTEX_QUANTUM_M) * VERTEX_QUANTUM_M
        self._pub_band.publish(polygon_stamped_cdr(band, stamp_ns, FRAME_ID))
        self._pub_object.publish(polygon_stamped_cdr(rod, stamp_ns, FRAME_ID))
        self._pub_gli.publish(Float64(data=state.gli))
        self._pub_hand.publish(Float64(data=state.hand_distance_m))
        if state.winding_turns is not None:
            self._pub_winding.publish(Float64(data=state.winding_turns))
        if state.tension_n is not None:
            self._pub_tension.publish(Float64(data=state.tension_n))
        if state.object_compression_m is not None:
            self._pub_compression.publish(Float64(data=state.object_compression_m))
        self._pub_markers.publish(scene_markers(state.band, state.rod, stamp))
        for event in state.events:
            self.events_seen.append(event)
            self._pub_events.publish(String(data=event))
            self.node.get_logger().warning(
                f'band world: {event} (GLI {state.gli:.3f}, hand distance '
                f'{state.hand_distance_m:.3f} m)', throttle_duration_sec=1.0)
        return state
