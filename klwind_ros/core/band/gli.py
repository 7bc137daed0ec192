"""Gaussian linking integral (GLI) of two polylines and their writhe matrix.

The GLI of curves gamma_1 and gamma_2 is the paper's Eq. (5),

    w = 1/(4 pi) int int (d gamma_1 x d gamma_2) . (gamma_1 - gamma_2) / |gamma_1 - gamma_2|^3,

which for two closed curves is their integer linking number. For straight segments (a, b) of
curve 1 and (c, d) of curve 2 the double integral is exact: the signed solid angle Omega of the
spherical quadrilateral with corners in the directions r_ac, r_ad, r_bd, r_bc, over 4 pi
(Klenin and Langowski 2000; the paper's Eq. 8-9 compute its magnitude Omega* as a sum of four
arcsines of products of unit normals, signed by sign(((d - c) x (b - a)) . (c - a))).

This module computes Omega as two geodesic triangles (r_ac, r_ad, r_bd) and (r_ac, r_bd, r_bc)
with the formula of Van Oosterom and Strackee (1983),

    Omega(x, y, z) = 2 atan2(x . (y x z), |x||y||z| + (x.y)|z| + (x.z)|y| + (y.z)|x|),

which is the same quantity without the arcsines, whose error grows like 1/sqrt(1 - s^2) where
the normals are nearly parallel (distant pairs); the figures are in docs/findings.md.

The paper's printed Eq. (9)-(10) drop the sign and the 1/(4 pi); that form is no invariant (the
Hopf link does not give +-1) and is offered as ``convention='paper'`` (|Omega| per pair) for
comparison only.

Pairs that are degenerate (coplanar, touching, collinear, zero length) contribute 0.
Arrays are (n, 3) for one curve or (batch..., n, 3) for many; batch shapes broadcast.
"""
from __future__ import annotations

import numpy as np
from numba import njit

CONVENTIONS = ('gauss', 'paper')
_FOUR_PI = 4.0 * np.pi


def _points(curve, closed: bool, name: str) -> np.ndarray:
    pts = np.asarray(curve, dtype=float)
    if pts.ndim < 2 or pts.shape[-1] != 3:
        raise ValueError(f'{name} must have shape (n, 3) or (batch, n, 3), got {pts.shape}')
    if pts.shape[-2] < 2:
        raise ValueError(f'{name} needs at least 2 points, got {pts.shape[-2]}')
    if not np.isfinite(pts).all():
        raise ValueError(f'{name} has non-finite coordinates (NaN or inf)')
    if closed:
        pts = np.concatenate([pts, pts[..., :1, :]], axis=-2)
    return pts


@njit(cache=True, nogil=True, error_model='numpy')
def _solid_angle_terms(pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """The two atan2 arguments of every segment pair's Omega, (4, batch, n_a - 1, n_b - 1):
    x.(y x z), 1 + x.y + x.z + y.z, x.(z x w), 1 + x.z + x.w + z.w; from vertices
    (batch, n_a, 3) and (batch, n_b, 3) (closed curves already repeat their first vertex).

    Compiled because the physics world asks for one GLI per update (48 x 7 pairs), which as
    array expressions cost a fifth of MuJoCo's own stepping (measured 2026-12-24:
    git show c876647:docs/performance.md, its GLI section). Each
    product and sum is taken in the order the array expressions took them, and the arctangents
    are left to numpy (whose atan2 rounds differently from the C library's in the last bit),
    so the GLI is the array expressions' to the bit (test_gli)."""
    nbatch, na, nb = pa.shape[0], pa.shape[1], pb.shape[1]
    out = np.empty((4, nbatch, na - 1, nb - 1))
    r = np.empty((na, nb, 3))
    for k in range(nbatch):
        # R[i, j] = q_j - p_i as unit vectors, once per vertex pair; a touching pair (zero
        # vector) gives NaN, and its segment pairs 0 in the end
        for i in range(na):
            for j in range(nb):
                d0 = pb[k, j, 0] - pa[k, i, 0]
                d1 = pb[k, j, 1] - pa[k, i, 1]
                d2 = pb[k, j, 2] - pa[k, i, 2]
                norm = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
                r[i, j, 0], r[i, j, 1], r[i, j, 2] = d0 / norm, d1 / norm, d2 / norm
        # the segment pair (i, j) has the corners x = r_ac = R[i,j], y = r_ad = R[i,j+1],
        # z = r_bd = R[i+1,j+1], w = r_bc = R[i+1,j]
        for i in range(na - 1):
            for j in range(nb - 1):
                x0, x1, x2 = r[i, j, 0], r[i, j, 1], r[i, j, 2]
                y0, y1, y2 = r[i, j + 1, 0], r[i, j + 1, 1], r[i, j + 1, 2]
                z0, z1, z2 = r[i + 1, j + 1, 0], r[i + 1, j + 1, 1], r[i + 1, j + 1, 2]
                w0, w1, w2 = r[i + 1, j, 0], r[i + 1, j, 1], r[i + 1, j, 2]
                xy = x0 * y0 + x1 * y1 + x2 * y2
                yz = y0 * z0 + y1 * z1 + y2 * z2
                zw = w0 * z0 + w1 * z1 + w2 * z2
                xw = x0 * w0 + x1 * w1 + x2 * w2
                xz = x0 * z0 + x1 * z1 + x2 * z2
                # x . (y x z) and x . (z x w), z x w = -(w x z)
                out[0, k, i, j] = (x0 * (y1 * z2 - y2 * z1) + x1 * (y2 * z0 - y0 * z2)
                                   + x2 * (y0 * z1 - y1 * z0))
                out[1, k, i, j] = 1.0 + xy + xz + yz
                out[2, k, i, j] = -(x0 * (w1 * z2 - w2 * z1) + x1 * (w2 * z0 - w0 * z2)
                                    + x2 * (w0 * z1 - w1 * z0))
                out[3, k, i, j] = 1.0 + xz + xw + zw
    return out


def writhe_matrix(curve_a, curve_b, closed_a: bool = False, closed_b: bool = False,
                  convention: str = 'gauss') -> np.ndarray:
    """Per segment pair contributions T[i, j] to the GLI.

    Parameters
    ----------
    curve_a, curve_b : array_like, shape (..., n_a, 3) and (..., n_b, 3)
        Polyline vertices; batch dimensions broadcast against each other.
    closed_a, closed_b : bool
        Whether the last vertex joins the first (one more segment).
    convention : {'gauss', 'paper'}
        ``'gauss'``: signed solid angle over 4 pi, so that ``T.sum()`` is Eq. (5).
        ``'paper'``: the unsigned Omega* of the paper's printed Eq. (9).

    Returns
    -------
    T : ndarray, shape (..., s_a, s_b)
        ``s_a`` = number of segments of curve a (n_a - 1, or n_a if closed), likewise s_b.
    """
    if convention not in CONVENTIONS:
        raise ValueError(f'convention must be one of {CONVENTIONS}, got {convention!r}')
    pa, pb = _points(curve_a, closed_a, 'curve_a'), _points(curve_b, closed_b, 'curve_b')
    if pa.ndim > 2 or pb.ndim > 2:
        batch = np.broadcast_shapes(pa.shape[:-2], pb.shape[:-2])
        pa = np.broadcast_to(pa, batch + pa.shape[-2:])
        pb = np.broadcast_to(pb, batch + pb.shape[-2:])
    batch = pa.shape[:-2]
    det_xyz, den_xyz, det_xzw, den_xzw = _solid_angle_terms(
        np.ascontiguousarray(pa.reshape((-1,) + pa.shape[-2:])),
        np.ascontiguousarray(pb.reshape((-1,) + pb.shape[-2:]))).reshape(
            (4,) + batch + (pa.shape[-2] - 1, pb.shape[-2] - 1))
    with np.errstate(invalid='ignore'):
        # with unit corners, tan(Omega / 2) = x.(y x z) / (1 + x.y + x.z + y.z); with this
        # corner order the fan is oriented against Eq. (5)'s integrand (the quadrature test
        # pins the sign), hence the minus
        omega = -2.0 * (np.arctan2(det_xyz, den_xyz) + np.arctan2(det_xzw, den_xzw))
    # Degenerate pairs contribute 0: touching ones are NaN here; coplanar ones (all corners
    # in one plane, both triple products 0) would otherwise give atan2(0, negative) = pi.
    omega[~np.isfinite(omega) | ((det_xyz == 0) & (det_xzw == 0))] = 0.0
    if convention == 'paper':
        return np.abs(omega)
    return omega / _FOUR_PI


def gli(curve_a, curve_b, closed_a: bool = False, closed_b: bool = False,
        convention: str = 'gauss'):
    """Gaussian linking integral of two polylines (the sum of :func:`writhe_matrix`).

    Returns
    -------
    w : float, or ndarray of the broadcast batch shape
        For two closed curves with ``convention='gauss'``, their linking number.
    """
    t = writhe_matrix(curve_a, curve_b, closed_a, closed_b, convention)
    w = t.sum(axis=(-2, -1))
    return float(w) if w.ndim == 0 else w


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel on a tiny problem, so that a node's
    first band update does not pay for it."""
    gli(np.eye(3), np.eye(3)[::-1] + 1.0, closed_a=True)
