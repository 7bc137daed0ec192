"""PolygonStamped read from its CDR bytes, checked against rclpy's and rosbags' serializers."""
import numpy as np
import pytest

from klwind_ros.data.bagio import polygon_stamped_cdr
from klwind_ros.data.polygon_cdr import read_polygon_stamped


@pytest.mark.parametrize('frame_id', ['', 'b', 'ba', 'bas', 'base', 'camera_link'])
@pytest.mark.parametrize('count', [0, 1, 7, 1000])
def test_the_bytes_of_both_serializers_read_back(frame_id, count):
    from geometry_msgs.msg import Point32, PolygonStamped
    from rclpy.serialization import serialize_message
    rng = np.random.default_rng(count)
    points = rng.normal(size=(count, 3)).astype(np.float32).astype(float)
    stamp_ns = 1_798_000_000_123_456_789
    msg = PolygonStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.polygon.points = [Point32(x=float(a), y=float(b), z=float(c)) for a, b, c in points]
    for data in (serialize_message(msg), polygon_stamped_cdr(points, stamp_ns, frame_id)):
        raw = read_polygon_stamped(data)
        assert (raw.stamp_ns, raw.frame_id, raw.count) == (stamp_ns, frame_id, count)
        np.testing.assert_array_equal(raw.points, points.reshape(-1, 3))
        capped = read_polygon_stamped(data, max_vertices=count - 1 if count else 0)
        assert capped.count == count
        assert (capped.points is None) == (count > 0)


def test_non_finite_vertices_are_read_as_they_are():
    data = polygon_stamped_cdr(np.array([[np.nan, 0, 0], [1, np.inf, 2], [0, 0, 0]]), 0, 'base')
    points = read_polygon_stamped(data).points
    assert np.isnan(points[0, 0]) and np.isinf(points[1, 1])


@pytest.mark.parametrize('data', [b'', b'\x00\x01\x00\x00', b'\x01\x00\x00\x00' + bytes(40),
                                  polygon_stamped_cdr(np.zeros((5, 3)), 0, 'base')[:-8]])
def test_bytes_that_are_no_polygon_are_refused(data):
    with pytest.raises(ValueError):
        read_polygon_stamped(data)
