"""Baxter forward kinematics and joint limits from the URDF, through pinocchio.

The URDF is the one shipped in the PyPI package ``example-robot-data``; another file can be
given explicitly or through the environment variable ``KLWIND_BAXTER_URDF``.
"""
from __future__ import annotations

import importlib.metadata
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pinocchio as pin

from .joints import arm_names

_URDF_IN_PACKAGE = ('cmeel.prefix/share/example-robot-data/robots/baxter_description/urdf/'
                    'baxter.urdf')


def default_urdf_path() -> Path:
    """Path of the Baxter URDF: ``$KLWIND_BAXTER_URDF`` or the one in example-robot-data."""
    env = os.environ.get('KLWIND_BAXTER_URDF')
    if env:
        path = Path(env)
    else:
        try:
            dist = importlib.metadata.distribution('example-robot-data')
        except importlib.metadata.PackageNotFoundError as exc:
            raise FileNotFoundError(
                'Baxter URDF not found: install example-robot-data or set KLWIND_BAXTER_URDF'
            ) from exc
        path = Path(str(dist.locate_file(_URDF_IN_PACKAGE)))
    if not path.is_file():
        raise FileNotFoundError(f'Baxter URDF not found at {path}')
    return path


@dataclass(frozen=True)
class JointLimits:
    """Position (rad) and velocity (rad/s) limits of a list of joints, from the URDF."""

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray

    def clip(self, q: np.ndarray) -> np.ndarray:
        """Clip positions of shape (..., n) into [lower, upper]."""
        return np.clip(q, self.lower, self.upper)

    def contains(self, q: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Whether each row of ``q`` (..., n) lies within the limits (widened by ``tol``)."""
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=-1)


class BaxterKinematics:
    """Forward kinematics of both Baxter arms.

    Parameters
    ----------
    urdf_path : path, optional
        URDF to load; default :func:`default_urdf_path`.
    """

    def __init__(self, urdf_path: str | os.PathLike | None = None) -> None:
        self.urdf_path = Path(urdf_path) if urdf_path else default_urdf_path()
        self.model = pin.buildModelFromUrdf(str(self.urdf_path))
        self.data = self.model.createData()
        self._q = pin.neutral(self.model)
        self._arm_idx = {side: np.array([self._q_index(n) for n in arm_names(side)])
                         for side in ('right', 'left')}
        self._frame_ids: dict[str, int] = {}     # frame name -> id (looked up once)

    def _q_index(self, joint: str) -> int:
        if not self.model.existJointName(joint):
            raise KeyError(f'{self.urdf_path} has no joint {joint!r}')
        jid = self.model.getJointId(joint)
        return self.model.joints[jid].idx_q

    def limits(self, joints: Sequence[str]) -> JointLimits:
        """Limits of the named joints, read from the URDF."""
        idx = np.array([self._q_index(n) for n in joints])
        return JointLimits(
            names=tuple(joints),
            lower=self.model.lowerPositionLimit[idx].copy(),
            upper=self.model.upperPositionLimit[idx].copy(),
            velocity=self.model.velocityLimit[idx].copy())

    def arm_limits(self, side: str = 'right') -> JointLimits:
        """Limits of one arm in s0 s1 e0 e1 w0 w1 w2 order."""
        return self.limits(arm_names(side))

    def frame_poses(self, frames: Sequence[str], right: Sequence[float] | None = None,
                    left: Sequence[float] | None = None) -> list[np.ndarray]:
        """Homogeneous transforms (4, 4) of named frames in the robot base frame.

        Parameters
        ----------
        frames : names of URDF frames (links or joints), e.g. ``'right_gripper'``.
        right, left : arm joint vectors, shape (7,), rad; an arm not given is at zero.
        """
        q = self._q.copy()
        for side, arm in (('right', right), ('left', left)):
            if arm is not None:
                arm = np.asarray(arm, dtype=float)
                if arm.shape != (7,) or not np.all(np.isfinite(arm)):
                    raise ValueError(f'{side} arm vector must be 7 finite values, got {arm!r}')
                q[self._arm_idx[side]] = arm
        pin.framesForwardKinematics(self.model, self.data, q)
        out = []
        for name in frames:
            fid = self._frame_ids.get(name)
            if fid is None:
                if not self.model.existFrame(name):
                    raise KeyError(f'{self.urdf_path} has no frame {name!r}')
                fid = self._frame_ids[name] = self.model.getFrameId(name)
            out.append(self.data.oMf[fid].homogeneous.copy())
        return out

    def gripper_poses(self, right: Sequence[float], left: Sequence[float]
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Poses (4, 4) of the right and left gripper frames for the two arm vectors."""
        pr, pl = self.frame_poses(('right_gripper', 'left_gripper'), right=right, left=left)
        return pr, pl

    def hand_distance(self, right: Sequence[float], left: Sequence[float]) -> float:
        """Distance (m) between the origins of the two gripper frames."""
        pr, pl = self.gripper_poses(right, left)
        return float(np.linalg.norm(pr[:3, 3] - pl[:3, 3]))
