"""Teaching speed: one scripted demonstration (IK and winding world at 1 kHz) with the
small-vector paths of this code against the same code with numpy's general ones, same run.

  .venv/bin/python bench/teacher_speed.py [--seed 100] [--repeat 2]

The reference puts back what the fast paths replaced (issue 13, deliver 4): ``np.cross`` for
``core.vec3.cross`` in the IK, the winding world and the band polygon, the object mount
recomputed on every call instead of once per direction, and the dense contact-loss sampling
of every band segment instead of the segments the exact pre-filter keeps. Both must give the
same demonstration bit for bit (joints, velocities, GLI, hand distance, winding progress,
events), which the bench checks before it reports; the shipped bags regenerate byte for byte
either way (test_demos). One core; the median of ``--repeat`` runs each, interleaved.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from contextlib import contextmanager
from pathlib import Path

os.environ.setdefault('OMP_NUM_THREADS', '1')
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from klwind_ros.core.band import scene, winding  # noqa: E402
from klwind_ros.core.robot import ik  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.teach import teacher  # noqa: E402
from klwind_ros.files import config_path  # noqa: E402


@contextmanager
def reference_paths():
    """numpy's general paths where the fast ones are."""
    saved = (ik.cross, winding.cross, scene.cross, scene.object_mount, scene._may_come_within)
    uncached = scene._mount.__wrapped__
    ik.cross = winding.cross = scene.cross = np.cross
    scene.object_mount = lambda geom: uncached(tuple(float(x) for x in geom.rod_direction))
    scene._may_come_within = lambda a, b, *args, **kwargs: np.ones(len(a), dtype=bool)
    try:
        yield
    finally:
        (ik.cross, winding.cross, scene.cross, scene.object_mount,
         scene._may_come_within) = saved


def teach(seed: int, geom, kin) -> tuple[float, tuple]:
    t0 = time.perf_counter()
    d = teacher.generate(seed, geom, kin=kin)
    return time.perf_counter() - t0, (d.right, d.right_velocity, d.gli, d.hand_distance_m,
                                      d.phi, d.events)


def same(a: tuple, b: tuple) -> bool:
    arrays = all(np.array_equal(x.view(np.uint64), y.view(np.uint64))
                 for x, y in zip(a[:5], b[:5]))
    return arrays and a[5] == b[5]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--seed', type=int, default=100)
    p.add_argument('--repeat', type=int, default=2)
    args = p.parse_args(argv)
    geom = scene.load_scene(config_path('scene.yaml'))
    kin = BaxterKinematics()
    fast, ref = [], []
    for _ in range(args.repeat):
        t, out_fast = teach(args.seed, geom, kin)
        fast.append(t)
        with reference_paths():
            t, out_ref = teach(args.seed, geom, kin)
        ref.append(t)
        if not same(out_fast, out_ref):
            print('error: the fast paths changed the demonstration', file=sys.stderr)
            return 1
    f, r = float(np.median(fast)), float(np.median(ref))
    print(f'one demonstration, seed {args.seed} ({len(out_fast[0])} samples at 1 kHz), '
          f'identical bit for bit; median of {args.repeat}:')
    print('| paths | time (s) | speed-up |\n|---|---|---|')
    print(f'| numpy general (reference) | {r:.1f} | 1.0x |')
    print(f'| small-vector, cached mount, contact pre-filter | {f:.1f} | {r / f:.2f}x |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
