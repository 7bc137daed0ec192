"""Inverse kinematics of one Baxter arm for a point position and the gripper's approach axis.

The task has 5 degrees of freedom: the position of a point of the arm (3; by default the
gripper frame, or for stirring motions the wrist centre, the w1 joint, so that the wrist joints
stir while shoulder and elbow stay calm) and the direction of the gripper's approach axis (2,
the roll about it is free). The arm's seventh joint and the free roll go to a posture
task in the null space, which keeps the wrist rolls away from their limits. Damped least
squares, joint limits enforced by clipping with a margin.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..vec3 import cross
from .joints import arm_names
from .kinematics import BaxterKinematics


@dataclass
class IKResult:
    q: np.ndarray                 # (7,), rad
    position_error_m: float
    direction_error_rad: float
    iterations: int


def _normal_basis(u: np.ndarray) -> np.ndarray:
    """Two unit vectors (2, 3) orthogonal to the unit vector u and to each other."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = cross(u, helper)
    a /= np.linalg.norm(a)
    return np.array([a, cross(u, a)])


class ArmIK:
    """Position + approach-direction IK of the ``side`` arm's gripper frame.

    Parameters
    ----------
    kin : kinematics model.
    side : 'right' or 'left'.
    posture : (7,) joint posture the null space pulls toward, rad.
    limit_margin_rad : distance kept from the URDF limits, rad.
    """

    def __init__(self, kin: BaxterKinematics, side: str, posture,
                 position_frame: str | None = None, limit_margin_rad: float = 0.05,
                 damping: float = 1e-3, posture_gain: float = 0.1) -> None:
        self.kin = kin
        self.model, self.data = kin.model, kin.model.createData()
        self.frame_id = self.model.getFrameId(f'{side}_gripper')
        self.point_id = self.model.getFrameId(position_frame or f'{side}_gripper')
        names = arm_names(side)
        self.q_idx = np.array([self.model.joints[self.model.getJointId(n)].idx_q for n in names])
        self.v_idx = np.array([self.model.joints[self.model.getJointId(n)].idx_v for n in names])
        limits = kin.arm_limits(side)
        # joints are used in proportion to their speed limits (scaled coordinates z with
        # dq = S z): the wrist (4 rad/s) stirs before shoulder and elbow (1.5 rad/s) do
        self._scale = limits.velocity / limits.velocity.max()
        self.lower = limits.lower + limit_margin_rad
        self.upper = limits.upper - limit_margin_rad
        self.posture = np.asarray(posture, dtype=float)
        self.damping = damping
        self.posture_gain = posture_gain
        self._q_full = pin.neutral(self.model)

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task point position (3,) and gripper approach axis (3,) for arm joints q (7,)."""
        self._q_full[self.q_idx] = q
        pin.framesForwardKinematics(self.model, self.data, self._q_full)
        return (self.data.oMf[self.point_id].translation.copy(),
                self.data.oMf[self.frame_id].rotation[:, 2].copy())

    def solve(self, q0, position, direction, iterations: int = 30,
              tolerance: float = 1e-6) -> IKResult:
        """Joints that put the task point at ``position`` (m) and the gripper's approach axis
        along ``direction`` (unit), starting from ``q0``."""
        q = np.clip(np.asarray(q0, dtype=float), self.lower, self.upper)
        direction = np.asarray(direction, dtype=float)
        direction = direction / np.linalg.norm(direction)
        position = np.asarray(position, dtype=float)
        for it in range(1, iterations + 1):
            self._q_full[self.q_idx] = q
            pin.computeJointJacobians(self.model, self.data, self._q_full)
            pin.updateFramePlacements(self.model, self.data)
            p = self.data.oMf[self.point_id].translation
            u = self.data.oMf[self.frame_id].rotation[:, 2]
            # direction error in the plane normal to the axis: 2 rows, the roll stays free
            basis = _normal_basis(u)
            e = np.concatenate([position - p, basis @ cross(u, direction)])
            if np.linalg.norm(e) < tolerance:
                break
            frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            j_point = pin.getFrameJacobian(self.model, self.data, self.point_id, frame)
            j_grip = pin.getFrameJacobian(self.model, self.data, self.frame_id, frame)
            j_task = np.vstack([j_point[:3, self.v_idx], basis @ j_grip[3:, self.v_idx]])
            j_scaled = j_task * self._scale
            jjt = j_scaled @ j_scaled.T + self.damping * np.eye(5)
            z = j_scaled.T @ np.linalg.solve(jjt, e)
            null = np.eye(7) - np.linalg.pinv(j_scaled, rcond=1e-6) @ j_scaled
            z += null @ (self.posture_gain * (self.posture - q) / self._scale)
            q = np.clip(q + self._scale * z, self.lower, self.upper)
        p, u = self.forward(q)
        return IKResult(q, float(np.linalg.norm(position - p)),
                        float(np.arccos(np.clip(np.dot(u, direction), -1, 1))), it)

    def solve_pose(self, q0, position, rotation, iterations: int = 30,
                   tolerance: float = 1e-6) -> IKResult:
        """Joints that put the gripper frame at ``position`` (m) with orientation
        ``rotation`` (3, 3): all 6 degrees of freedom, for motions that turn the held object
        about axes other than its own (a twist about the band line, a spin about the
        vertical), where the free roll of :meth:`solve` would not follow. The seventh joint
        goes to the posture task. ``direction_error_rad`` is the whole rotation error."""
        q = np.clip(np.asarray(q0, dtype=float), self.lower, self.upper)
        position = np.asarray(position, dtype=float)
        rotation = np.asarray(rotation, dtype=float)
        frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for it in range(1, iterations + 1):
            self._q_full[self.q_idx] = q
            pin.computeJointJacobians(self.model, self.data, self._q_full)
            pin.updateFramePlacements(self.model, self.data)
            placement = self.data.oMf[self.frame_id]
            e = np.concatenate([position - placement.translation,
                                pin.log3(rotation @ placement.rotation.T)])
            if np.linalg.norm(e) < tolerance:
                break
            j_task = pin.getFrameJacobian(self.model, self.data, self.frame_id,
                                          frame)[:, self.v_idx]
            j_scaled = j_task * self._scale
            jjt = j_scaled @ j_scaled.T + self.damping * np.eye(6)
            z = j_scaled.T @ np.linalg.solve(jjt, e)
            null = np.eye(7) - np.linalg.pinv(j_scaled, rcond=1e-6) @ j_scaled
            z += null @ (self.posture_gain * (self.posture - q) / self._scale)
            q = np.clip(q + self._scale * z, self.lower, self.upper)
        self._q_full[self.q_idx] = q
        pin.framesForwardKinematics(self.model, self.data, self._q_full)
        placement = self.data.oMf[self.frame_id]
        return IKResult(q, float(np.linalg.norm(position - placement.translation)),
                        float(np.linalg.norm(pin.log3(rotation @ placement.rotation.T))), it)
