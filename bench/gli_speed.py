"""GLI speed: klwind_ros.core.gli against a straightforward per-pair Python loop, same run.

  .venv/bin/python bench/gli_speed.py

The reference loop is the paper's recipe written plainly (Klenin-Langowski normals, Eq. 8-9,
signed, over 4 pi), one segment pair at a time, as in PyElastica's ``_compute_link`` before
numba. Both are checked to agree before they are timed. Figures: one 7 x 7 evaluation (the
paper's 7-segment band and object) and a batch of 10,000 configurations, on one core.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault('OMP_NUM_THREADS', '1')
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from klwind_ros.core.band.gli import gli  # noqa: E402


def gli_loop(curve_a: np.ndarray, curve_b: np.ndarray) -> float:
    """The GLI of two open polylines, one segment pair at a time."""
    total = 0.0
    for i in range(len(curve_a) - 1):
        a, b = curve_a[i], curve_a[i + 1]
        for j in range(len(curve_b) - 1):
            c, d = curve_b[j], curve_b[j + 1]
            r_ac, r_ad, r_bc, r_bd = c - a, d - a, c - b, d - b
            normals = [np.cross(r_ac, r_ad), np.cross(r_ad, r_bd),
                       np.cross(r_bd, r_bc), np.cross(r_bc, r_ac)]
            norms = [np.linalg.norm(n) for n in normals]
            if min(norms) == 0:
                continue
            n = [v / m for v, m in zip(normals, norms)]
            omega = sum(np.arcsin(np.clip(np.dot(n[k], n[(k + 1) % 4]), -1, 1))
                        for k in range(4))
            sign = np.sign(np.dot(np.cross(d - c, b - a), r_ac))
            total += sign * omega / (4 * np.pi)
    return total


def best_of(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> int:
    rng = np.random.default_rng(0)
    band, rod = rng.normal(size=(8, 3)), rng.normal(size=(8, 3)) + 0.5
    assert abs(gli(band, rod) - gli_loop(band, rod)) < 1e-9

    n_single = 2000
    ours_single = best_of(lambda: [gli(band, rod) for _ in range(n_single)], 5) / n_single
    loop_single = best_of(lambda: gli_loop(band, rod), 20)

    batch = 10_000
    bands = rng.normal(size=(batch, 8, 3))
    rods = rng.normal(size=(batch, 8, 3)) + 0.5
    w = gli(bands, rods)
    sub = 200
    assert np.allclose(w[:sub], [gli_loop(a, b) for a, b in zip(bands[:sub], rods[:sub])],
                       atol=1e-9)
    ours_batch = best_of(lambda: gli(bands, rods), 5)
    loop_sub = best_of(lambda: [gli_loop(a, b) for a, b in zip(bands[:sub], rods[:sub])], 2)
    loop_batch = loop_sub * batch / sub

    print(f'GLI speed, numpy {np.__version__}, {os.cpu_count()} cores (one used)')
    print('| case | klwind_ros.core.gli | per-pair loop | speed-up | target |')
    print('|---|---|---|---|---|')
    print(f'| one 7 x 7 evaluation | {ours_single * 1e6:.1f} us | {loop_single * 1e6:.0f} us | '
          f'{loop_single / ours_single:.0f}x | <= 50 us |')
    print(f'| 10,000 configurations, 7 x 7 | {ours_batch:.3f} s | {loop_batch:.1f} s '
          f'(timed on {sub}, scaled) | {loop_batch / ours_batch:.0f}x | <= 0.5 s |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
