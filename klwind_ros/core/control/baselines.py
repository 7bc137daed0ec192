"""Baselines the KL policy is measured against: replaying the nearest demonstration.

Both choose, for the target hand distance, the demonstration whose winding was done nearest
to it (by the median hand distance of its second half) among those that wind at least the
count asked (a set of one- and two-winding demonstrations: a one-winding replay cannot wind
twice), and play its right-arm positions at
the model rate, time-indexed from the first tick; for one winding the replay stops at the
demonstration's single-winding plateau and holds there.

- ``ReplayController(..., closed_loop=False)``: open loop, the demonstration's positions
  ``lookahead`` ticks ahead as the commands (the same command rule as the planner's, so the
  servo's lag is treated alike), whatever the arm does.
- ``ReplayController(..., closed_loop=True)``: the same replay tracked in closed loop: the
  command adds the arm's tracking error to the demonstrated position, ``q_demo(t + h) +
  gain * (q_demo(t) - q_measured)``, a position servo on the demonstration.

They share the planner's measurement checks and limiter (:class:`Controller`), so the safety
rules are the same and only the choice of motion differs.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ..band.levels import series_levels
from .config import PlannerConfig
from .controller import Controller, windings_at


@dataclass
class DemoTrack:
    """One demonstration at the model rate: right-arm positions (N, 7), hand distance (N,) m
    and GLI (N,)."""

    position: np.ndarray
    hand_distance_m: np.ndarray
    gli: np.ndarray

    @property
    def winding_hand_m(self) -> float:
        return float(np.median(self.hand_distance_m[len(self.hand_distance_m) // 2:]))

    def cut_index(self, windings: int) -> int:
        """The last sample of the replay: the end, or the single-winding plateau's end."""
        if windings != 1:
            return len(self.gli) - 1
        levels = series_levels(np.arange(len(self.gli)) * 0.01, self.gli)
        if levels['single'] is None:
            return len(self.gli) - 1
        reached = np.flatnonzero(self.gli >= levels['single'] - 0.02)
        return int(reached[0]) if len(reached) else len(self.gli) - 1


class ReplayController(Controller):
    """Replays the demonstration nearest ``H_ref`` (see the module docstring).

    Parameters
    ----------
    model : the trained model (its scene, rate and levels; its HMM is not used).
    demos : the demonstrations as :class:`DemoTrack` at the model rate.
    config : the planner's settings (targets, lookahead, limiter, timeouts).
    closed_loop : track the demonstration in closed loop (see above).
    gain : the tracking gain of the closed-loop replay.
    """

    def __init__(self, model, demos: list[DemoTrack], config: PlannerConfig = PlannerConfig(),
                 kin=None, closed_loop: bool = False, gain: float = 1.0) -> None:
        if not demos:
            raise ValueError('a replay needs at least one demonstration')
        self.demos, self.closed_loop, self.gain = demos, bool(closed_loop), float(gain)
        super().__init__(model, config, kin)

    def retarget(self, config: PlannerConfig) -> None:
        w_ref = self.check(config)
        windings = config.windings or (1 if self.levels['double'] is None
                                       or w_ref < self.levels['double'] - 0.5 else 2)
        # the demonstrations that wind as often as asked (all of them if none does)
        able = [k for k, d in enumerate(self.demos)
                if windings_at(float(d.gli[-1]), self.levels) >= windings] \
            or list(range(len(self.demos)))
        k = min(able, key=lambda k: abs(self.demos[k].winding_hand_m - config.H_ref))
        self.demo_index_ = k
        track = self.demos[k]
        self.track_ = track.position[:track.cut_index(windings) + 1]
        self.limiter = self._make_limiter(config, self.rate_hz)
        self.config, self.w_ref_, self.solve_seconds_ = config, w_ref, 0.0
        self._t = 0

    @property
    def t(self) -> int:
        return self._t

    @property
    def tick_hz(self) -> float:
        return self.rate_hz

    def tick(self, q, qdot=None, gli=None):
        joints = self.trusted_joints(q, qdot)
        if joints is None:
            return None
        q, _ = joints
        self.limiter.follow(q)
        n = len(self.track_)
        target = self.track_[min(self._t + self.config.lookahead, n - 1)]
        if self.closed_loop:
            target = target + self.gain * (self.track_[min(self._t, n - 1)] - q)
        self._t += 1
        return self.limiter(target).copy()

    def expected_gli(self) -> float:
        return float('nan')

    def cost_to_go(self) -> float:
        return float('nan')


class ControllerKind(str, enum.Enum):
    """The controllers a closed loop can run."""

    KL = 'kl'                                   # the planner: latent KL control
    REPLAY = 'replay'                           # baseline (a): open-loop replay
    REPLAY_CLOSED_LOOP = 'replay-closed-loop'   # baseline (b): the replay, tracked


def make_controller(kind: ControllerKind | str, model, config: PlannerConfig, kin=None,
                    demos: list[DemoTrack] | None = None) -> Controller:
    """A controller of the given kind (the replays need ``demos``)."""
    kind = ControllerKind(kind)
    if kind is ControllerKind.KL:
        return Controller(model, config, kin)
    if demos is None:
        raise ValueError(f'controller {kind.value}: needs the demonstrations')
    return ReplayController(model, demos, config, kin,
                            closed_loop=kind is ControllerKind.REPLAY_CLOSED_LOOP)
