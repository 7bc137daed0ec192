"""core/vec3: the small-vector cross product must be np.cross bit for bit, since the teacher's
IK uses it and the shipped demonstrations regenerate byte for byte (test_demos)."""
import numpy as np

from klwind_ros.core.vec3 import cross


def test_cross_is_numpys_bit_for_bit():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(2000, 3)) * 10.0 ** rng.integers(-8, 8, size=(2000, 1))
    b = rng.normal(size=(2000, 3))
    b[::7] = a[::7] * 3.0                       # parallel pairs: exact cancellations
    b[::11, 2] = 0.0
    got = np.array([cross(x, y) for x, y in zip(a, b)])
    assert np.array_equal(got.view(np.uint64), np.cross(a, b).view(np.uint64))
    # lists and mixed inputs, as the callers pass them
    assert np.array_equal(cross([0.0, 0.0, 1.0], a[0]), np.cross([0.0, 0.0, 1.0], a[0]))


def test_cross_is_anticommutative_and_orthogonal():
    a, b = np.array([0.3, -1.2, 2.0]), np.array([1.5, 0.25, -0.75])
    c = cross(a, b)
    assert np.array_equal(c, -cross(b, a))
    assert abs(c @ a) < 1e-12 and abs(c @ b) < 1e-12
