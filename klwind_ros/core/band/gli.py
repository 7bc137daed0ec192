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


def _components_first(pts: np.ndarray) -> np.ndarray:
    return pts.T if pts.ndim == 2 else np.moveaxis(pts, -1, 0)


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return (u * v).sum(axis=0)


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
    pa, pb = _components_first(pa), _components_first(pb)         # (3, ..., n)
    # R[:, i, j] = q_j - p_i for every vertex pair. The segment pair (i, j) has the corners
    # x = r_ac = R[i,j], y = r_ad = R[i,j+1], z = r_bd = R[i+1,j+1], w = r_bc = R[i+1,j];
    # everything below is computed once per vertex pair or neighbour pair and shared.
    r = pb[..., None, :] - pa[..., :, None]
    with np.errstate(invalid='ignore', divide='ignore'):
        r /= np.sqrt(_dot(r, r))     # unit vectors; a touching pair (zero vector) gives NaN
        r1, r2 = r[[1, 2, 0]], r[[2, 0, 1]]              # u x v = u1 v2 - u2 v1, permuted
        row_cross = r1[..., :, :-1] * r2[..., :, 1:] - r2[..., :, :-1] * r1[..., :, 1:]
        col_cross = r1[..., :-1, :] * r2[..., 1:, :] - r2[..., :-1, :] * r1[..., 1:, :]
        row_dot = _dot(r[..., :, :-1], r[..., :, 1:])   # R[i,j] . R[i,j+1]
        col_dot = _dot(r[..., :-1, :], r[..., 1:, :])   # R[i,j] . R[i+1,j]
        x, z = r[..., :-1, :-1], r[..., 1:, 1:]
        xy, yz, zw, xw = (row_dot[..., :-1, :], col_dot[..., :, 1:], row_dot[..., 1:, :],
                          col_dot[..., :, :-1])
        xz = _dot(x, z)
        det_xyz = _dot(x, col_cross[..., :, 1:])        # x . (y x z)
        det_xzw = -_dot(x, row_cross[..., 1:, :])       # x . (z x w), z x w = -(w x z)
        # with unit corners, tan(Omega / 2) = x.(y x z) / (1 + x.y + x.z + y.z); with this
        # corner order the fan is oriented against Eq. (5)'s integrand (the quadrature test
        # pins the sign), hence the minus
        omega = -2.0 * (np.arctan2(det_xyz, 1.0 + xy + xz + yz)
                        + np.arctan2(det_xzw, 1.0 + xz + xw + zw))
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
