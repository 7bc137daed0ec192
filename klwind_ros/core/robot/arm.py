"""The mock Baxter's arm: a position servo, and the simulated arm built on it.

:class:`ArmServo` is a first-order lag toward a target. It is deliberately simple and
conservative: it never moves a joint faster than its (scaled) velocity limit, never outside the
URDF position limits. :class:`SimulatedArm` adds what the robot does around it (it holds when
commands stop coming, as the real robot does after 0.2 s) and the disturbances of the
robustness study (sensor noise, command latency, a push). The mock node's servo mode and the
core closed loop both run a :class:`SimulatedArm`, so the two cannot drift apart.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from .kinematics import JointLimits

#: The mock's servo lag and command timeout (the real robot holds 0.2 s after commands stop).
TIME_CONSTANT_S = 0.05
COMMAND_TIMEOUT_S = 0.2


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

    def __init__(self, limits: JointLimits, q0, time_constant_s: float = TIME_CONSTANT_S,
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
        self._index = {n: i for i, n in enumerate(limits.names)}

    def check(self, names, positions) -> tuple[list[str], np.ndarray]:
        """A command's names and positions, checked: as (list, float array).

        Raises
        ------
        ValueError
            For no joints, an unknown or repeated joint name, a length mismatch or a
            non-finite position.
        """
        names = list(names)
        positions = np.asarray(positions, dtype=float).reshape(-1)
        if not names:
            raise ValueError('command names no joints')
        if len(names) != len(positions):
            raise ValueError(f'command has {len(names)} names and {len(positions)} positions')
        if not np.all(np.isfinite(positions)):
            raise ValueError(f'command has non-finite positions {positions.tolist()}')
        unknown = [n for n in names if n not in self._index]
        if unknown:
            raise ValueError(f'command names joints this arm does not have: {unknown}')
        if len(set(names)) != len(names):
            raise ValueError(f'command names a joint twice: {names}')
        return names, positions

    def set_target(self, names, positions) -> ClampReport | None:
        """Set the target of the named joints (a subset is allowed), clamped into the limits.

        Returns
        -------
        report : ClampReport or None
            What had to be clamped, or None if the command was within the limits.

        Raises
        ------
        ValueError
            For a malformed command (see :meth:`check`).
        """
        names, positions = self.check(names, positions)
        idx = np.array([self._index[n] for n in names], dtype=int)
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


MAX_STEP_S = 0.1     # a longer gap between updates (a stalled process) is taken as this


@dataclass(frozen=True)
class Disturbance:
    """What a simulated arm is disturbed with, for robustness studies (all off by default).

    noise_rad : std of Gaussian noise on the reported joint positions, rad (sensor noise; the
        velocities are reported clean).
    noise_seed : seed of that noise.
    latency_s : commands take effect this much later, s.
    push_at_s : this long after the first command, s, the arm is moved by ``push_rad`` (an
        external push); None: no push.
    push_rad : (7,) the push, rad; the servo then pulls the arm back toward the commands.
    push_duration_s : the push moves the arm along a smooth (raised-cosine) ramp over this
        long, s, as a shove does; 0: a jump between two samples (in the physics world the
        object then crosses the band at metres per second, which no hand does).
    """

    noise_rad: float = 0.0
    noise_seed: int = 0
    latency_s: float = 0.0
    push_at_s: float | None = None
    push_rad: tuple = (0.0,) * 7
    push_duration_s: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.noise_rad <= 0.1:
            raise ValueError(f'noise_rad must be in [0, 0.1] rad, got {self.noise_rad}')
        if not 0.0 <= self.latency_s <= 1.0:
            raise ValueError(f'latency_s must be in [0, 1] s, got {self.latency_s}')
        if self.push_at_s is not None and not 0.0 <= self.push_at_s < np.inf:
            raise ValueError(f'push_at_s must be >= 0 s, got {self.push_at_s}')
        push = np.asarray(self.push_rad, dtype=float)
        if push.shape != (7,) or not np.all(np.isfinite(push)):
            raise ValueError(f'push_rad must be 7 finite angles (rad), got {self.push_rad}')
        if not 0.0 <= self.push_duration_s <= 2.0:
            raise ValueError(f'push_duration_s must be in [0, 2] s, got {self.push_duration_s}')

    def push_fraction(self, since_s: float) -> float:
        """How much of the push has happened ``since_s`` after it began, 0 to 1."""
        if self.push_duration_s <= 0 or since_s >= self.push_duration_s:
            return 1.0 if since_s >= 0 else 0.0
        return 0.5 - 0.5 * float(np.cos(np.pi * max(since_s, 0.0) / self.push_duration_s))


@dataclass
class ArmNote:
    """Something the arm did that its owner may want to log: 'clamped' (with the report),
    'pushed', or 'holding' (commands stopped)."""

    kind: str
    report: ClampReport | None = None


class SimulatedArm:
    """The mock Baxter's right arm: an :class:`ArmServo` with the real robot's command
    timeout and the disturbances of :class:`Disturbance`, on a clock the owner gives.

    The mock node drives it with its wall clock, the core closed loop with simulated time;
    both get the same rule: commands take effect ``latency_s`` after they arrive, the push
    comes ``push_at_s`` after the first command, the arm holds where it is once commands are
    older than ``command_timeout_s``, and the noise is on the reported positions only.

    Parameters
    ----------
    limits : URDF limits of the arm.
    q0 : (7,) start pose, rad.
    time_constant_s, velocity_scale : of the servo (see :class:`ArmServo`).
    command_timeout_s : hold after commands stop for this long, s (the robot: 0.2 s).
    disturbance : noise, latency, push.
    """

    def __init__(self, limits: JointLimits, q0, time_constant_s: float = TIME_CONSTANT_S,
                 velocity_scale: float = 1.0, command_timeout_s: float = COMMAND_TIMEOUT_S,
                 disturbance: Disturbance = Disturbance()) -> None:
        if not command_timeout_s > 0:
            raise ValueError(f'command_timeout_s must be > 0, got {command_timeout_s}')
        self.servo = ArmServo(limits, q0, time_constant_s, velocity_scale)
        self.command_timeout_s = float(command_timeout_s)
        self.disturbance = disturbance
        self._rng = np.random.default_rng(disturbance.noise_seed)
        self._pending: deque = deque()            # (due time s, names, positions)
        self._t_s: float | None = None
        self.first_command_s: float | None = None
        self.last_command_s: float | None = None
        self.holding = True
        self._push_start_s: float | None = None
        self._push_done = 0.0                     # fraction of the push applied so far
        self.clamped = 0
        self.rejected = 0

    @property
    def pushed(self) -> bool:
        """Whether the push has begun."""
        return self._push_start_s is not None

    @property
    def q(self) -> np.ndarray:
        """True joint positions (7,), rad."""
        return self.servo.q

    @property
    def velocity(self) -> np.ndarray:
        return self.servo.velocity

    def command(self, t_s: float, names, positions) -> None:
        """A position command received at ``t_s``; it takes effect ``latency_s`` later.

        Raises
        ------
        ValueError
            For a malformed command (see :meth:`ArmServo.check`); it is counted and dropped.
        """
        try:
            names, positions = self.servo.check(names, positions)
        except ValueError:
            self.rejected += 1
            raise
        self._pending.append((t_s + self.disturbance.latency_s, names, positions))

    def advance(self, t_s: float) -> list[ArmNote]:
        """Move the arm on to time ``t_s`` (s, non-decreasing); returns what happened."""
        notes = []
        dt = 0.0 if self._t_s is None else min(max(t_s - self._t_s, 0.0), MAX_STEP_S)
        self._t_s = t_s
        while self._pending and self._pending[0][0] <= t_s:
            _, names, positions = self._pending.popleft()
            report = self.servo.set_target(names, positions)
            self.last_command_s = t_s
            if self.first_command_s is None:
                self.first_command_s = t_s
            self.holding = False
            if report is not None:
                self.clamped += 1
                notes.append(ArmNote('clamped', report))
        d = self.disturbance
        if (d.push_at_s is not None and not self.pushed and self.first_command_s is not None
                and t_s - self.first_command_s >= d.push_at_s):
            self._push_start_s = t_s
            notes.append(ArmNote('pushed'))
        if self._push_start_s is not None and self._push_done < 1.0:
            # the push's increment since the last step (all of it at once without a duration)
            done = d.push_fraction(t_s - self._push_start_s)
            self.servo.displace((done - self._push_done) * np.asarray(d.push_rad))
            self._push_done = done
        if (not self.holding and self.last_command_s is not None
                and t_s - self.last_command_s > self.command_timeout_s):
            self.servo.hold()
            self.holding = True
            notes.append(ArmNote('holding'))
        self.servo.step(dt)
        return notes

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """What the arm reports: positions (7,) with the sensor noise, velocities (7,)."""
        q = self.servo.q.copy()
        if self.disturbance.noise_rad > 0:
            q += self._rng.normal(0.0, self.disturbance.noise_rad, len(q))
        return q, self.servo.velocity.copy()
