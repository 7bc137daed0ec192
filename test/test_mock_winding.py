"""mock_baxter's winding world over DDS: band, object, GLI, hand distance, markers."""
import time

import numpy as np

from klwind_ros.core.gli import gli
from klwind_ros.core.kinematics import BaxterKinematics
from klwind_ros.core.scene import load_scene, rod_polyline
from klwind_ros.core.teacher import LEFT_HOLD, START_RIGHT
from klwind_ros.nodeutil import config_path


def test_servo_mock_publishes_the_band_state(nodes, rclpy_context):
    import rclpy
    from geometry_msgs.msg import PolygonStamped
    from std_msgs.msg import Float64
    from visualization_msgs.msg import MarkerArray
    from klwind_ros.winding_topics import polygon_points

    mock = nodes('mock_baxter', {'mode': 'servo', 'band_rate_hz': 50.0})
    assert mock.wait_for_output('servo mode')
    node = rclpy.create_node('winding_listener')
    got = {k: [] for k in ('band', 'object', 'gli', 'hand', 'phi', 'markers')}
    for key, topic, kind in (('band', '/klwind/band', PolygonStamped),
                             ('object', '/klwind/object', PolygonStamped),
                             ('gli', '/klwind/gli', Float64),
                             ('hand', '/klwind/hand_distance', Float64),
                             ('phi', '/klwind/winding', Float64),
                             ('markers', '/klwind/markers', MarkerArray)):
        node.create_subscription(kind, topic, lambda m, k=key: got[k].append(m), 10)
    try:
        deadline = time.monotonic() + 30
        while min(len(v) for v in got.values()) < 5 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
    assert min(len(v) for v in got.values()) >= 5, {k: len(v) for k, v in got.items()}
    band = polygon_points(got['band'][-1])
    rod = polygon_points(got['object'][-1])
    assert got['band'][-1].header.frame_id == 'base'
    geom = load_scene(config_path('scene.yaml'))
    kin = BaxterKinematics()
    right_pose, left_pose = kin.gripper_poses(START_RIGHT, LEFT_HOLD)
    # the object is the rod of the configured start pose (vertices on a 0.12 mm grid)
    np.testing.assert_allclose(rod, rod_polyline(right_pose, geom), atol=1e-4)
    assert abs(got['gli'][-1].data - gli(band, rod, closed_a=True)) < 2e-3
    assert 0.9 < got['gli'][-1].data < 1.25                  # hooked, not wound
    assert got['phi'][-1].data == 0.0
    assert abs(got['hand'][-1].data - kin.hand_distance(START_RIGHT, LEFT_HOLD)) < 1e-9
    markers = got['markers'][-1].markers
    assert [m.color.b > 0.5 for m in markers] == [True, False]   # band blue, object red
    assert len(markers[0].points) == len(band) + 1             # closed line strip
