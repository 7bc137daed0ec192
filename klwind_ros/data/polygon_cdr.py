"""geometry_msgs/PolygonStamped read from its CDR bytes, the vertex count before the vertices.

The planner subscribes to the band polygon raw: rclpy's own deserialisation builds a Python
Point32 object per vertex, which for a 10,000-vertex polygon at 10 Hz took half of the
control loop's time (bench/planner_band_flood.py). Read here, a polygon's frame and vertex
count are known from its first bytes, so an oversized one is refused for the cost of a few
slices, and an accepted one becomes an array in one ``numpy.frombuffer``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_ENCAPSULATION = 4          # CDR: representation id and options, before the payload


@dataclass
class RawPolygon:
    """What a serialized PolygonStamped says: stamp (ns), frame, vertex count, and the
    vertices (n, 3) as float (None when not read: more than the caller's maximum)."""

    stamp_ns: int
    frame_id: str
    count: int
    points: np.ndarray | None


def _aligned(offset: int, size: int) -> int:
    """``offset`` moved on to the next multiple of ``size`` counted from the payload."""
    rel = offset - _ENCAPSULATION
    return offset + (-rel) % size


def read_polygon_stamped(data: bytes | memoryview, max_vertices: int | None = None
                         ) -> RawPolygon:
    """Parse a serialized geometry_msgs/PolygonStamped (little-endian CDR).

    Raises
    ------
    ValueError
        For bytes that are not such a message (another encoding, too short, a count that
        does not fit the bytes).
    """
    data = memoryview(data).cast('B')
    if len(data) < 20 or data[0] != 0 or data[1] not in (1, 3):
        raise ValueError('not a little-endian CDR message')
    sec = int.from_bytes(data[4:8], 'little', signed=True)
    nanosec = int.from_bytes(data[8:12], 'little')
    length = int.from_bytes(data[12:16], 'little')
    end = 16 + length
    if length < 1 or end > len(data):
        raise ValueError('frame_id does not fit the message')
    frame = bytes(data[16:end - 1]).decode('utf-8', errors='replace')
    at = _aligned(end, 4)
    if at + 4 > len(data):
        raise ValueError('no vertex count')
    count = int.from_bytes(data[at:at + 4], 'little')
    at += 4
    if at + 12 * count > len(data):
        raise ValueError(f'{count} vertices do not fit the message')
    points = None
    if max_vertices is None or count <= max_vertices:
        points = np.frombuffer(data, dtype='<f4', count=3 * count, offset=at) \
            .reshape(count, 3).astype(float)
    return RawPolygon(sec * 1_000_000_000 + nanosec, frame, count, points)
