"""A band estimator from joint states alone, tried on the physics demonstrations (issue 33).

  .venv/bin/python bench/studies/estimator_count.py [--bags bags/physics] [--every 5]

The estimator never sees the band. It counts wraps from the right arm's motion and places a
band polygon from the forward kinematics and the count; the physics demonstrations' recorded
band (the MuJoCo band they were screened on) is the truth it is scored against.

The count rule (the plunge's signature, measured on the shipped set): a *pointing* starts when
the object's axis comes within ``--point-deg`` (30) of the line from its hook point to the
fork's pegs; while pointing, the object's roll about its own axis is accumulated (unwrapped,
against the pegs' axis projected across the object); the pointing ends when the axis is more
than ``--level-deg`` (60) from that line, and it adds a wrap if the roll's largest excursion
reached ``--roll-deg`` (150). The valve (a spin of the object held level) is no pointing, so
it adds nothing.

The polygon: the physics world's own starting band for that many wraps at the poses now
(:func:`klwind_ros.core.band.physics.starting_band`, the band the world builds for the starts
``hooked``, ``wound1``, ``wound2``), whose GLI with the object's polyline is the estimate.

Printed per demonstration: the true count (from the recorded band's GLI), the estimated
count, the share of samples with abs(GLI_estimated - GLI_physics) <= 0.15, and the worst over
the last second. Figures: the note on issue 33 (session 18).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros.core.band.gli import gli  # noqa: E402
from klwind_ros.core.band.physics import load_physics, starting_band, tool_peg  # noqa: E402
from klwind_ros.core.band.scene import load_scene, rod_axis, rod_polyline  # noqa: E402
from klwind_ros.core.robot.joints import LEFT_ARM, RIGHT_ARM  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.data import bagio  # noqa: E402
from klwind_ros.data.band_series import read_band_series  # noqa: E402
from klwind_ros.files import config_path  # noqa: E402


class WrapCounter:
    """The count rule of the module docstring, fed one pair of gripper poses at a time."""

    def __init__(self, geom, physics, point_deg=30.0, level_deg=60.0, roll_deg=150.0) -> None:
        self.geom, self.physics = geom, physics
        self.point, self.level, self.roll_min = point_deg, level_deg, np.radians(roll_deg)
        self.wraps, self._pointing, self._roll, self._peak, self._prev = 0, False, 0.0, 0.0, 0.0

    def update(self, right_pose: np.ndarray, left_pose: np.ndarray) -> int:
        base, u = rod_axis(right_pose, self.geom)
        peg, peg_axis = tool_peg(left_pose, self.physics.peg_offset_m, self.physics.peg_axis)
        to_fork = peg - (base + self.geom.hook_position_m * u)
        angle = np.degrees(np.arccos(np.clip(u @ to_fork / np.linalg.norm(to_fork), -1, 1)))
        ref = peg_axis - (peg_axis @ u) * u
        x = right_pose[:3, 0] - (right_pose[:3, 0] @ u) * u
        roll = float(np.arctan2(np.cross(ref, x) @ u, ref @ x))
        if not self._pointing and angle < self.point:
            self._pointing, self._roll, self._peak, self._prev = True, 0.0, 0.0, roll
        elif self._pointing:
            self._roll += (roll - self._prev + np.pi) % (2 * np.pi) - np.pi
            self._prev = roll
            if abs(self._roll) > abs(self._peak):
                self._peak = self._roll
            if angle > self.level:
                self.wraps += abs(self._peak) >= self.roll_min
                self._pointing = False
        return self.wraps


def estimated_gli(geom, physics, right_pose, left_pose, wraps: int) -> float:
    """The GLI of the world's starting band for ``wraps`` wraps at these poses."""
    band, _ = starting_band(geom, physics, right_pose, left_pose, wraps)
    return gli(band, rod_polyline(right_pose, geom), closed_a=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--bags', type=Path, default=REPO / 'bags' / 'physics')
    parser.add_argument('--every', type=int, default=5, help='score every n-th band sample')
    parser.add_argument('--point-deg', type=float, default=30.0)
    parser.add_argument('--level-deg', type=float, default=60.0)
    parser.add_argument('--roll-deg', type=float, default=150.0)
    args = parser.parse_args(argv)
    manifest = json.loads((args.bags / 'demos.json').read_text())
    geom = load_scene(config_path('scene.yaml'))
    physics = load_physics(config_path('scene.yaml'),
                           config_path(Path(manifest['mock_baxter']['physics_file']).name))
    kin = BaxterKinematics()
    print('| demo | wraps (true / estimated) | samples within 0.15 | worst, last second |')
    print('|---|---|---|---|')
    for entry in manifest['demos']:
        bag = args.bags / entry['name']
        joints = bagio.read_joint_states(bag, RIGHT_ARM + LEFT_ARM)
        truth = read_band_series(bag, geom, kin, joints=joints)
        rows = np.minimum(np.searchsorted(joints.stamp_ns, truth.stamp_ns),
                          len(joints.position) - 1)
        counter = WrapCounter(geom, physics, args.point_deg, args.level_deg, args.roll_deg)
        t = (truth.stamp_ns - truth.stamp_ns[0]) * 1e-9
        err, last = [], []
        # the counter sees every joint state up to each scored band sample
        k = 0
        for i in range(0, len(rows), args.every):
            while k <= rows[i]:
                q = joints.position[k]
                right, left = kin.frame_poses(('right_gripper', 'left_gripper'), right=q[:7],
                                              left=q[7:])
                wraps = counter.update(right, left)
                k += 1
            e = abs(estimated_gli(geom, physics, right, left, wraps) - truth.gli[i])
            err.append(e)
            if t[i] > t[-1] - 1.0:
                last.append(e)
        true_wraps = int(round((truth.gli[-1] - truth.gli[0]) / 0.975))
        print(f'| {entry["name"]} | {true_wraps} / {counter.wraps} | '
              f'{np.mean(np.array(err) <= 0.15):.0%} | {max(last):.3f} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
