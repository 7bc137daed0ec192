"""Small-vector helpers for the per-sample loops (IK, the winding world, the band polygon).

``np.cross`` spends about 20 us moving axes and checking shapes for one pair of 3-vectors;
the teacher's IK and the winding world call it about 30 times per sample, which made it a
third of the time to teach a demonstration. :func:`cross` does the same three differences
of products in the same order, so its result is bit for bit ``np.cross``'s (test_vec3).
"""
from __future__ import annotations

import numpy as np


def cross(a, b) -> np.ndarray:
    """The cross product of two 3-vectors, (3,): ``np.cross(a, b)`` for 1-D inputs."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
