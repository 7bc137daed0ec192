"""The closed loop of planner and mock Baxter in one process, without ROS.

The planner node and the mock Baxter's servo mode, as their core parts: each control tick (at
the model rate) the executor filters its belief with the measured joints and GLI and
commands; the command limiter makes the command safe; the servo follows it for the tick at
1 kHz; the winding world updates the band. This is what the nodes do over DDS, minus the
transport's timing noise, so it answers "what does this model and these costs do" in
seconds, deterministically. Disturbances for the robustness study: joint-state noise,
command latency, and a push (a step added to the arm's position mid-run).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .executor import CommandLimiter, LatentExecutor
from .hmm import SparseGaussianHMM
from .kinematics import BaxterKinematics
from .klcontrol import KLPolicy
from .scene import SceneGeometry
from .servo import ArmServo
from .winding import WindingWorld

SERVO_RATE_HZ = 1000.0


@dataclass
class Disturbance:
    """What the loop is disturbed with.

    noise_rad : std of Gaussian noise on the measured joint positions, rad.
    latency_s : commands reach the servo this much later, s (rounded to servo steps).
    push_time_s, push_rad : at push_time_s the arm's position jumps by push_rad (7,), rad.
    seed : RNG seed of the noise.
    """

    noise_rad: float = 0.0
    latency_s: float = 0.0
    push_time_s: float | None = None
    push_rad: tuple = ()
    seed: int = 0


def windings_at(gli: float, levels: dict) -> int:
    """Windings a GLI stands for: 0, 1 or 2, whichever of the model's measured levels
    (``levels['hooked']``, ``['single']``, ``['double']``) is nearest."""
    names = ('hooked', 'single', 'double')
    return int(np.argmin([abs(gli - levels[n]) for n in names]))


@dataclass
class Run:
    """One closed-loop run, sampled each control tick: t_s (N,), gli (N,), hand_m (N,),
    right (N, 7) measured positions, commands (N, 7), events list of (tick, event)."""

    t_s: np.ndarray
    gli: np.ndarray
    hand_m: np.ndarray
    right: np.ndarray
    commands: np.ndarray
    events: list = field(default_factory=list)
    clamped: int = 0

    def windings(self, levels: dict) -> int:
        """Windings reached at the end (see :func:`windings_at`)."""
        return windings_at(self.gli[-1], levels)

    def hand_rmse_m(self, hand_ref_m: float) -> float:
        return float(np.sqrt(np.mean((self.hand_m - hand_ref_m) ** 2)))


def simulate(hmm: SparseGaussianHMM, policy: KLPolicy, geom: SceneGeometry,
             start_right: np.ndarray, left: np.ndarray, rate_hz: float, seconds: float,
             state_gli: np.ndarray | None = None, lookahead: int = 15, gli_sigma: float = 0.1,
             velocity_scale: float = 0.5, time_constant_s: float = 0.05,
             disturbance: Disturbance = Disturbance(),
             kin: BaxterKinematics | None = None, observer=None,
             observe_velocities: bool = False) -> Run:
    """Run planner and mock in closed loop for ``seconds`` from ``start_right`` (7,), rad,
    with the left arm held at ``left`` (7,). After the horizon the command is held.
    ``observer(tick, executor, servo)``, if given, is called after each command."""
    kin = kin or BaxterKinematics()
    limits = kin.arm_limits('right')
    rng = np.random.default_rng(disturbance.seed)
    servo = ArmServo(limits, start_right, time_constant_s, 1.0)
    executor = LatentExecutor(hmm, policy, lookahead, state_gli, gli_sigma, observe_velocities)
    limiter = CommandLimiter(limits, velocity_scale, 1.0 / rate_hz)
    world = WindingWorld(geom)
    substeps = max(int(round(SERVO_RATE_HZ / rate_hz)), 1)
    dt = 1.0 / (rate_hz * substeps)
    delay = int(round(disturbance.latency_s / dt))
    pending: list[np.ndarray] = []
    ticks = int(round(seconds * rate_hz))
    push_tick = (None if disturbance.push_time_s is None
                 else int(round(disturbance.push_time_s * rate_hz)))
    names = limits.names
    state = world.update(*kin.gripper_poses(servo.q, left))
    out_t, out_gli, out_hand, out_q, out_cmd, events = [], [], [], [], [], []
    for tick in range(ticks):
        if tick == push_tick:
            servo.displace(disturbance.push_rad)
        # as mock_baxter: the noise is on the reported positions, not the velocities
        measured = servo.q + rng.normal(0.0, disturbance.noise_rad, len(servo.q)) \
            if disturbance.noise_rad > 0 else servo.q.copy()
        velocity = servo.velocity
        if limiter.last is None:
            limiter.start(measured)
        if executor.t < policy.horizon:
            executor.update(np.r_[measured, velocity], state.gli)
            command = limiter(executor.command())
        else:
            command = limiter.last
        if observer is not None:
            observer(tick, executor, servo)
        for _ in range(substeps):
            pending.append(command)
            if len(pending) > delay:
                servo.set_target(names, pending.pop(0))
            servo.step(dt)
        state = world.update(*kin.gripper_poses(servo.q, left))
        events += [(tick, e) for e in state.events]
        out_t.append((tick + 1) / rate_hz)
        out_gli.append(state.gli)
        out_hand.append(state.hand_distance_m)
        out_q.append(servo.q.copy())
        out_cmd.append(command)
    return Run(np.array(out_t), np.array(out_gli), np.array(out_hand), np.array(out_q),
               np.array(out_cmd), events, limiter.clamped)
