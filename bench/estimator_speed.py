"""Speed of the band estimator: one joint state's count and placement, against the GLI of the
polygon it places (what the planner computes from each polygon it is sent), in the same run.

  .venv/bin/python bench/estimator_speed.py [--repeats 3]

On the recorded joints of bags/physics/demo_00 (1,814 joint states, both arms): per joint
state the forward kinematics of both grippers, :meth:`BandEstimator.update` (the count and the
placed band, 120 vertices, and its GLI) and, as the reference, the GLI alone of the same
polygons. The best of ``--repeats`` runs of each, interleaved. The robot publishes its joint
states at 100 Hz: the estimator keeps up while an update takes well under 10 ms.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from klwind_ros.core.band.estimator import BandEstimator  # noqa: E402
from klwind_ros.core.band.gli import gli  # noqa: E402
from klwind_ros.core.band.physics import physics_from_dict  # noqa: E402
from klwind_ros.core.band.scene import load_scene  # noqa: E402
from klwind_ros.core.robot.joints import LEFT_ARM, RIGHT_ARM  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.data import bagio  # noqa: E402
from klwind_ros.files import config_path  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeats', type=int, default=3)
    args = parser.parse_args(argv)
    bags = REPO / 'bags' / 'physics'
    manifest = json.loads((bags / 'demos.json').read_text())
    geom = load_scene(config_path('scene.yaml'))
    physics = physics_from_dict(manifest['physics'], bags / 'demos.json')
    kin = BaxterKinematics()
    joints = bagio.read_joint_states(bags / 'demo_00', RIGHT_ARM + LEFT_ARM).position
    frames = ('right_gripper', 'left_gripper')
    placed = []
    best = {'update': float('inf'), 'gli': float('inf')}
    for _ in range(args.repeats):
        estimator = BandEstimator(geom, physics, quantum_m=2.0 ** -13)
        t0 = time.perf_counter()
        out = [estimator.update(*kin.frame_poses(frames, right=q[:7], left=q[7:]))
               for q in joints]
        best['update'] = min(best['update'], (time.perf_counter() - t0) / len(joints))
        placed = [(e.band, e.object) for e in out]
        t0 = time.perf_counter()
        for band, rod in placed:
            gli(band, rod, closed_a=True)
        best['gli'] = min(best['gli'], (time.perf_counter() - t0) / len(placed))
    print(f'{len(joints)} joint states; per joint state: estimator (FK, count, placement, GLI) '
          f'{best["update"] * 1e3:.3f} ms, the GLI alone {best["gli"] * 1e3:.3f} ms, ratio '
          f'{best["update"] / best["gli"]:.1f}; {0.01 / best["update"]:.0f} times the 100 Hz '
          'joint-state rate')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
