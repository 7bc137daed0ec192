"""mock_baxter's winding world over DDS: band, object, GLI, hand distance, markers."""
import time

import numpy as np

from klwind_ros.core.band.gli import gli
from klwind_ros.core.band.scene import load_scene, rod_polyline
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.files import config_path, load_poses

START_RIGHT, LEFT_HOLD = load_poses()['start_right'], load_poses()['left_hold']


def listen(topics, count, timeout_s=30.0):
    """Messages on ``topics`` (key -> (name, type)) until each has ``count`` (or timeout)."""
    import rclpy
    node = rclpy.create_node('band_listener')
    got = {k: [] for k in topics}
    for key, (topic, kind) in topics.items():
        node.create_subscription(kind, topic, lambda m, k=key: got[k].append(m), 10)
    try:
        deadline = time.monotonic() + timeout_s
        while min(len(v) for v in got.values()) < count and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
    assert min(len(v) for v in got.values()) >= count, {k: len(v) for k, v in got.items()}
    return got


def test_servo_mock_publishes_the_band_state(nodes, rclpy_context):
    from geometry_msgs.msg import PolygonStamped
    from std_msgs.msg import Float64
    from visualization_msgs.msg import MarkerArray

    from klwind_ros.ros.band_topics import polygon_points

    mock = nodes('mock_baxter', {'mode': 'servo', 'band_rate_hz': 50.0})
    assert mock.wait_for_output('servo mode')
    got = listen({'band': ('/klwind/band', PolygonStamped),
                  'object': ('/klwind/object', PolygonStamped),
                  'gli': ('/klwind/gli', Float64), 'hand': ('/klwind/hand_distance', Float64),
                  'phi': ('/klwind/winding', Float64),
                  'markers': ('/klwind/markers', MarkerArray)}, 5)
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


def test_servo_mock_with_the_physics_band(nodes, rclpy_context):
    """world:=physics: the same topics from the simulated band, plus its tension; the band
    wound once (band_start wound1) at a holding pose reads about two."""
    import pytest
    pytest.importorskip('mujoco')
    from geometry_msgs.msg import PolygonStamped
    from std_msgs.msg import Float64

    from klwind_ros.teach.moves import holding_pose
    from klwind_ros.ros.band_topics import polygon_points
    kin = BaxterKinematics()
    hold = holding_pose(kin, 0.30, np.array(LEFT_HOLD), np.array(START_RIGHT))
    mock = nodes('mock_baxter', {'mode': 'servo', 'world': 'physics', 'band_start': 'wound1',
                                 'initial_right': hold.tolist()})
    assert mock.wait_for_output('servo mode', 30)
    got = listen({'band': ('/klwind/band', PolygonStamped),
                  'object': ('/klwind/object', PolygonStamped),
                  'gli': ('/klwind/gli', Float64), 'tension': ('/klwind/tension', Float64)}, 50)
    band = polygon_points(got['band'][-1])
    rod = polygon_points(got['object'][-1])
    assert len(band) == 48                                   # the simulated nodes
    assert abs(got['gli'][-1].data - gli(band, rod, closed_a=True)) < 5e-3
    assert 1.7 < got['gli'][-1].data < 2.0
    assert 1.0 < got['tension'][-1].data < 6.0               # taut, N


def test_the_band_comes_at_the_rate_asked(nodes, rclpy_context):
    """band_rate_hz equal to publish_rate_hz (both 100 Hz, the defaults): a band with (nearly)
    every joint state, counted over the same messages. Checked against its full period, a
    band was missed on every timer tick that came a little early: 58 to 76 Hz of the 100
    asked in the physics main job."""
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    mock = nodes('mock_baxter', {'mode': 'servo'})
    assert mock.wait_for_output('servo mode')
    node = rclpy.create_node('rate_listener')
    got = {'joints': 0, 'gli': 0}
    heard = set()

    def on(key):
        def count(msg):
            if key == 'joints' and len(msg.name) < 14:
                return                           # the grippers' one-name messages (10 Hz)
            heard.add(key)
            if len(heard) == 2:                  # counted from when both are heard
                got[key] += 1
        return count
    node.create_subscription(JointState, '/robot/joint_states', on('joints'), 100)
    node.create_subscription(Float64, '/klwind/gli', on('gli'), 100)
    try:
        deadline = time.monotonic() + 60
        while got['joints'] < 400 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
    assert got['joints'] >= 400, got
    assert got['gli'] >= 0.9 * got['joints'], got
