"""Position servo of one arm: first-order lag toward a target, within velocity and joint limits.

This is the mock Baxter's model of a position-controlled arm. It is deliberately simple and
conservative: it never moves a joint faster than its (scaled) velocity limit, never outside the
URDF position limits, and it holds when commands stop coming (as the real robot does after
0.2 s without commands).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import JointLimits


@dataclass
class ClampReport:
    """How a command was changed to fit the limits: which joints, from what to what."""

    joints: tuple[str, ...]
    requested: np.ndarray
    clamped: np.ndarray


class ArmServo:
    """First-order lag servo of an arm.

    Parameters
    ----------
    limits : URDF limits of the arm's joints.
    q0 : ndarray (n,), initial positions, rad (clipped into the limits).
    time_constant_s : lag time constant, s (> 0).
    velocity_scale : fraction of the URDF velocity limits the servo may use, in (0, 1].
    """

    def __init__(self, limits: JointLimits, q0, time_constant_s: float = 0.05,
                 velocity_scale: float = 1.0) -> None:
        if not time_constant_s > 0:
            raise ValueError(f'time_constant_s must be > 0, got {time_constant_s}')
        if not 0 < velocity_scale <= 1:
            raise ValueError(f'velocity_scale must be in (0, 1], got {velocity_scale}')
        self.limits = limits
        self.time_constant_s = float(time_constant_s)
        self.max_velocity = limits.velocity * velocity_scale
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != limits.lower.shape or not np.all(np.isfinite(q0)):
            raise ValueError(f'initial pose must be {limits.lower.shape[0]} finite values, '
                             f'got {q0!r}')
        self.q = limits.clip(q0)
        self.velocity = np.zeros_like(self.q)
        self.target = self.q.copy()

    def set_target(self, names, positions) -> ClampReport | None:
        """Set the target of the named joints (a subset is allowed), clamped into the limits.

        Returns
        -------
        report : ClampReport or None
            What had to be clamped, or None if the command was within the limits.

        Raises
        ------
        ValueError
            For an unknown joint name, a length mismatch or a non-finite position.
        """
        positions = np.asarray(positions, dtype=float)
        if len(names) != len(positions):
            raise ValueError(f'command has {len(names)} names and {len(positions)} positions')
        if not np.all(np.isfinite(positions)):
            raise ValueError(f'command has non-finite positions {positions.tolist()}')
        index = {n: i for i, n in enumerate(self.limits.names)}
        unknown = [n for n in names if n not in index]
        if unknown:
            raise ValueError(f'command names joints this arm does not have: {unknown}')
        idx = np.array([index[n] for n in names], dtype=int)
        clamped = np.clip(positions, self.limits.lower[idx], self.limits.upper[idx])
        self.target[idx] = clamped
        changed = clamped != positions
        if np.any(changed):
            return ClampReport(tuple(np.asarray(names)[changed]), positions[changed],
                               clamped[changed])
        return None

    def hold(self) -> None:
        """Stop where the arm is."""
        self.target = self.q.copy()

    def displace(self, offset_rad) -> None:
        """An external push: the arm jumps by ``offset_rad`` (n,), rad (within the limits),
        and stays there until the next command."""
        self.q = self.limits.clip(self.q + np.asarray(offset_rad, dtype=float))
        self.target = self.q.copy()

    def step(self, dt_s: float) -> np.ndarray:
        """Advance by ``dt_s`` seconds and return the new positions (n,)."""
        if dt_s <= 0:
            self.velocity[:] = 0.0
            return self.q
        # The exact solution of the lag over dt, so large steps do not overshoot the target.
        lagged = self.target + (self.q - self.target) * np.exp(-dt_s / self.time_constant_s)
        max_step = self.max_velocity * dt_s
        new_q = self.limits.clip(self.q + np.clip(lagged - self.q, -max_step, max_step))
        self.velocity = (new_q - self.q) / dt_s
        self.q = new_q
        return self.q
