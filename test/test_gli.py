"""The GLI against independent references: links, a closed form, quadrature, PyElastica."""
import warnings

import numpy as np
import pytest
from scipy import integrate
from scipy.spatial.transform import Rotation

from klwind_ros.core.band.gli import gli, writhe_matrix


def circle(n=120, radius=1.0, center=(0, 0, 0), normal_axis=2):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = np.zeros((n, 3))
    axes = [a for a in range(3) if a != normal_axis]
    pts[:, axes[0]] = radius * np.cos(t)
    pts[:, axes[1]] = radius * np.sin(t)
    return pts + np.asarray(center, dtype=float)


def torus_link_components(n_twists, samples=600, major=2.0, minor=0.7):
    """The two components of the torus link T(2, 2n): each goes once around the torus' hole
    and n times around its tube, half a turn apart."""
    t = np.linspace(0, 2 * np.pi, samples, endpoint=False)
    out = []
    for k in (0, 1):
        phi = n_twists * t + k * np.pi
        rho = major + minor * np.cos(phi)
        out.append(np.c_[rho * np.cos(t), rho * np.sin(t), minor * np.sin(phi)])
    return out


def whitehead_link(samples=800):
    """A figure-eight loop (one self-crossing, lobes of opposite sense) and a loop that threads
    both lobes in the same direction: linked, with linking number 0."""
    t = np.linspace(0, 2 * np.pi, samples, endpoint=False)
    eight = np.c_[2 * np.cos(t), 0.3 * np.sin(t), np.sin(2 * t)]
    # through lobe x>0 at x=1 (+y), out to x=3 and back (-y) above, across to x=-1 (+y),
    # out to x=-3 and back (-y) below, and home: a closed polygon
    threader = np.array([[1, -2, 0], [1, 2, 0], [3, 2, 2], [3, -2, 2], [-1, -2, 2.5],
                         [-1, -2, 0], [-1, 2, 0], [-3, 2, -2], [-3, -2, -2], [1, -2, -2.5]],
                        dtype=float)
    return eight, threader


def test_hopf_link_is_minus_or_plus_one():
    a = circle()
    b = circle(center=(1, 0, 0), normal_axis=1)
    assert gli(a, b, True, True) == pytest.approx(-1.0, abs=1e-9)
    assert gli(a[::-1], b, True, True) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize('n', [1, 2, 3, 4])
def test_torus_links_give_n(n):
    a, b = torus_link_components(n)
    assert abs(gli(a, b, True, True)) == pytest.approx(n, abs=1e-9)


def test_whitehead_link_is_zero_and_each_lobe_links_once():
    eight, threader = whitehead_link()
    assert gli(eight, threader, True, True) == pytest.approx(0.0, abs=1e-9)
    lobe = eight[:len(eight) // 4 + 1]
    # the lobe x > 0 alone, closed through the crossing, links the threader once
    lobe = np.vstack([eight[-len(eight) // 4:], lobe])
    assert abs(gli(lobe, threader, True, True)) == pytest.approx(1.0, abs=1e-9)


def test_unlinked_circles_are_zero():
    assert gli(circle(), circle(center=(3, 0, 0)), True, True) == pytest.approx(0, abs=1e-12)


@pytest.mark.parametrize('a,b,h', [(1, 1, 1), (0.5, 2.0, 0.3), (3.0, 0.1, 2.0)])
def test_perpendicular_segments_closed_form(a, b, h):
    seg1 = np.array([[-a, 0, 0], [a, 0, 0]])
    seg2 = np.array([[0, -b, h], [0, b, h]])
    expected = np.arctan(a * b / (h * np.sqrt(a * a + b * b + h * h))) / np.pi
    assert abs(gli(seg1, seg2)) == pytest.approx(expected, abs=1e-12)
    if (a, b, h) == (1, 1, 1):
        assert abs(gli(seg1, seg2)) == pytest.approx(1 / 6, abs=1e-12)


def _eq5_quadrature(p, q):
    """Eq. (5) for two straight segments by adaptive double quadrature."""
    (a, b), (c, d) = p, q

    def integrand(t, s):
        r = (a + s * (b - a)) - (c + t * (d - c))
        return np.dot(np.cross(b - a, d - c), r) / np.linalg.norm(r) ** 3

    value, _ = integrate.dblquad(integrand, 0, 1, 0, 1, epsabs=1e-13, epsrel=1e-12)
    return value / (4 * np.pi)


def test_matches_numerical_double_integration_of_eq5():
    rng = np.random.default_rng(5)
    for _ in range(25):
        p, q = rng.normal(size=(2, 2, 3))
        q += rng.normal(scale=0.5, size=3)
        assert gli(p, q) == pytest.approx(_eq5_quadrature(p, q), abs=1e-8)


def random_loop(rng, n=40, center=(0, 0, 0)):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    coef = rng.normal(size=(3, 3, 2))
    pts = sum(coef[:, k, 0][None] * np.cos((k + 1) * t)[:, None]
              + coef[:, k, 1][None] * np.sin((k + 1) * t)[:, None] for k in range(3))
    return pts + np.asarray(center)


def test_matches_pyelastica_compute_link_on_random_closed_curves():
    knot_theory = pytest.importorskip(
        'elastica.rod.knot_theory',
        reason='pyelastica is a test-only dependency (tools/requirements.txt); not installed')
    rng = np.random.default_rng(11)
    for _ in range(20):
        a = random_loop(rng)
        b = random_loop(rng, center=rng.normal(scale=0.8, size=3))
        closed_a, closed_b = np.vstack([a, a[:1]]), np.vstack([b, b[:1]])
        peer = knot_theory._compute_link(closed_a.T[None].copy(), closed_b.T[None].copy())[0]
        ours = gli(a, b, True, True)
        assert ours == pytest.approx(peer, abs=1e-9)
        assert ours == pytest.approx(round(ours), abs=1e-9)


def test_invariances():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(9, 3)), rng.normal(size=(6, 3)) + 0.3
    w = gli(a, b)
    rot = Rotation.random(random_state=4).as_matrix()
    shift = rng.normal(size=3)
    assert gli(a @ rot.T + shift, b @ rot.T + shift) == pytest.approx(w, abs=1e-12)
    assert gli(2.7 * a, 2.7 * b) == pytest.approx(w, abs=1e-12)
    assert gli(a[::-1], b) == pytest.approx(-w, abs=1e-12)
    assert gli(a, b[::-1]) == pytest.approx(-w, abs=1e-12)
    assert gli(b, a) == pytest.approx(w, abs=1e-12)
    mirror = np.diag([1.0, 1.0, -1.0])
    assert gli(a @ mirror, b @ mirror) == pytest.approx(-w, abs=1e-12)
    assert abs(w) > 1e-3      # so the checks above are not about zero


def test_writhe_matrix_shape_and_sum():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(8, 3)), rng.normal(size=(8, 3))
    t_open = writhe_matrix(a, b)
    assert t_open.shape == (7, 7)
    assert t_open.sum() == pytest.approx(gli(a, b), abs=1e-15)
    assert writhe_matrix(a, b, closed_a=True).shape == (8, 7)
    assert writhe_matrix(a, b, closed_a=True, closed_b=True).shape == (8, 8)
    # each entry is the GLI of its own segment pair
    assert t_open[2, 5] == pytest.approx(gli(a[2:4], b[5:7]), abs=1e-15)


def test_batches_broadcast_and_equal_single_evaluations():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(50, 8, 3))
    b = rng.normal(size=(8, 3))
    w = gli(a, b)
    assert w.shape == (50,)
    np.testing.assert_allclose(w, [gli(x, b) for x in a], atol=1e-15)
    b2 = rng.normal(size=(50, 8, 3))
    np.testing.assert_allclose(gli(a, b2), [gli(x, y) for x, y in zip(a, b2)], atol=1e-15)
    assert gli(a.reshape(5, 10, 8, 3), b).shape == (5, 10)


def test_paper_convention_is_the_unsigned_solid_angle():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(8, 3)), rng.normal(size=(8, 3))
    gauss = writhe_matrix(a, b)
    paper = writhe_matrix(a, b, convention='paper')
    np.testing.assert_allclose(np.abs(paper), 4 * np.pi * np.abs(gauss), atol=1e-12)
    # and it is no invariant: the Hopf link does not give +-1
    hopf = gli(circle(), circle(center=(1, 0, 0), normal_axis=1), True, True,
               convention='paper')
    assert abs(abs(hopf) - 1) > 0.1


@pytest.mark.parametrize('p,q', [
    ([[0, 0, 0], [1, 0, 0]], [[0, 1, 0], [1, 1, 0]]),        # coplanar, parallel
    ([[0, 0, 0], [1, 0, 0]], [[0.5, -1, 0], [0.5, 1, 0]]),   # coplanar, crossing
    ([[0, 0, 0], [1, 0, 0]], [[1, 0, 0], [1, 1, 1]]),        # touching at an end
    ([[0, 0, 0], [1, 0, 0]], [[2, 0, 0], [3, 0, 0]]),        # collinear
    ([[0, 0, 0], [0, 0, 0]], [[0, 1, 0], [1, 1, 1]]),        # zero-length segment
    ([[0, 0, 0], [1, 0, 0]], [[0, 0, 0], [1, 0, 0]]),        # identical
])
def test_degenerate_pairs_give_zero_without_warnings(p, q):
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        for convention in ('gauss', 'paper'):
            value = gli(np.array(p, float), np.array(q, float), convention=convention)
            assert np.isfinite(value)
            if convention == 'gauss':
                assert value == 0.0


@pytest.mark.parametrize('bad,match', [
    (np.array([[0, 0, np.nan], [1, 0, 0]]), 'non-finite'),
    (np.array([[0, 0, np.inf], [1, 0, 0]]), 'non-finite'),
    (np.array([[0, 0, 0]]), 'at least 2 points'),
    (np.zeros((4, 2)), r'shape \(n, 3\)'),
    (np.zeros(3), r'shape \(n, 3\)'),
])
def test_bad_input_raises(bad, match):
    good = np.array([[0, 1, 0], [1, 1, 1]], float)
    with pytest.raises(ValueError, match=match):
        gli(bad, good)
    with pytest.raises(ValueError, match=match):
        gli(good, bad)


def test_unknown_convention():
    with pytest.raises(ValueError, match='convention'):
        gli(np.zeros((2, 3)), np.ones((2, 3)), convention='writhe')


def test_coplanar_segments_in_a_tilted_plane_stay_near_zero():
    """Rounding leaves the triple products tiny but not zero; the value must stay tiny."""
    rng = np.random.default_rng(8)
    rot = Rotation.random(random_state=9).as_matrix()
    for _ in range(200):
        p = np.c_[rng.uniform(-1, 1, (2, 2)), np.zeros(2)]
        q = np.c_[rng.uniform(-1, 1, (2, 2)) + [3.0, 0.0], np.zeros(2)]   # apart in x
        assert abs(gli(p @ rot.T, q @ rot.T)) < 1e-9


def _array_writhe(pa, pb):
    """The solid angles as whole-array expressions (the form the compiled kernel replaced,
    kept here to check it against): Omega per segment pair of open vertex lists (n, 3)."""
    r = pb[None, :, :] - pa[:, None, :]
    with np.errstate(invalid='ignore', divide='ignore'):
        r = r / np.sqrt((r * r).sum(axis=2))[..., None]
        x, y, z, w = r[:-1, :-1], r[:-1, 1:], r[1:, 1:], r[1:, :-1]

        def dot(u, v):
            return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1] + u[..., 2] * v[..., 2]

        def cross(u, v):
            return np.stack([u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1],
                             u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2],
                             u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]], axis=-1)

        det_xyz, det_xzw = dot(x, cross(y, z)), -dot(x, cross(w, z))
        omega = -2.0 * (np.arctan2(det_xyz, 1.0 + dot(x, y) + dot(x, z) + dot(y, z))
                        + np.arctan2(det_xzw, 1.0 + dot(x, z) + dot(x, w) + dot(w, z)))
    omega[~np.isfinite(omega) | ((det_xyz == 0) & (det_xzw == 0))] = 0.0
    return omega / (4 * np.pi)


def test_the_compiled_kernel_gives_the_array_expressions_to_the_bit():
    """The kernel takes every product and sum in the order the array form does, and leaves
    the arctangents to numpy: the same bits, on random curves (open and closed, touching
    vertices, a coplanar pair) and in a batch, so that nothing recorded from the GLI moves."""
    rng = np.random.default_rng(7)
    cases = [(rng.normal(size=(rng.integers(2, 50), 3)), rng.normal(size=(rng.integers(2, 9), 3)))
             for _ in range(40)]
    touching = rng.normal(size=(6, 3))
    cases.append((touching, np.vstack([touching[2], rng.normal(size=(3, 3))])))
    cases.append((np.array([[0., 0, 0], [1, 0, 0], [1, 1, 0]]),
                  np.array([[0., 0, 0], [0, 1, 0], [2, 2, 0]])))
    for a, b in cases:
        assert np.array_equal(writhe_matrix(a, b), _array_writhe(a, b))
        closed = np.vstack([a, a[:1]])
        assert np.array_equal(writhe_matrix(a, b, closed_a=True), _array_writhe(closed, b))
    batch = rng.normal(size=(3, 20, 3))
    rod = rng.normal(size=(8, 3))
    assert np.array_equal(writhe_matrix(batch, rod),
                          np.stack([_array_writhe(one, rod) for one in batch]))
