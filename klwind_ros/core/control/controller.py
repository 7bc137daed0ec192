"""The planner, without ROS: targets -> policy; measurements -> a safe command, each tick.

:class:`Controller` is the one implementation of the planner's loop. The planner node turns
its parameters into a :class:`~klwind_ros.core.control.config.PlannerConfig`, gives the
controller each tick's joint states and band polygon, and publishes what it returns; the core
closed loop (:mod:`klwind_ros.core.simulation`), the benches and the main job use the same
object. What it does each tick:

1. check the measurement: positions and velocities finite, seven of them; a band polygon with
   finite vertices, at least three. What it cannot trust it does not use: an untrusted joint
   state gives no command (the node then publishes nothing, so a real arm holds), an
   untrusted band polygon gives no GLI feedback for that tick;
2. filter the latent belief and form the command (:class:`LatentExecutor`);
3. limit it (:class:`CommandLimiter`): inside the URDF limits, no joint faster than
   ``velocity_scale`` of its limit, the first command from the measured pose, and from it
   again after a pause (:meth:`Controller.pause`) or when the arm is further from the last
   command than it can lag (``servo_lag_s``, ``servo_lag_margin_rad``);
4. after the horizon, hold the last command.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..band.gli import gli as gli_of
from ..band.gli import warm_up as gli_warm_up
from ..band.levels import levels_text
from ..band.scene import SceneGeometry, rod_polyline, scene_from_dict
from ..robot.kinematics import BaxterKinematics, JointLimits
from .config import PlannerConfig
from .executor import CommandLimiter, ExecutorSettings, LatentExecutor, check_diagonal
from .hand_shift import HandShift, hand_directions
from .klcontrol import KLPolicy, quadratic_costs, solve

LEVEL_NAMES = ('hooked', 'single', 'double')
#: s the command must stand still for a stall (stall_push_s; core/control/executor.py)
STALL_WINDOW_S = 0.2


def target_gli(config: PlannerConfig, levels: dict) -> float:
    """The GLI the config asks for: the model's measured level with ``windings`` 1 or 2,
    ``w_ref`` otherwise. ValueError for two windings from a model whose demonstrations wind
    once."""
    if config.windings:
        level = levels['single' if config.windings == 1 else 'double']
        if level is None:
            raise ValueError(f'windings: {config.windings}: the model\'s demonstrations wind '
                             'once only, so there is no two-winding level to aim at')
        return float(level)
    return float(config.w_ref)


def windings_at(gli: float, levels: dict) -> int:
    """Windings a GLI stands for: 0, 1 or 2, whichever of the measured levels
    (``levels['hooked']``, ``['single']``, ``['double']``) is nearest; without a double
    level, 2 is a GLI more than a winding (the single level's rise) above the single."""
    if levels.get('double') is None:
        step = levels['single'] - levels['hooked']
        return int(np.argmin([abs(gli - levels['hooked']), abs(gli - levels['single']),
                              abs(gli - levels['single'] - step)]))
    return int(np.argmin([abs(gli - levels[n]) for n in LEVEL_NAMES]))


#: the states whose expected hand distance lies this near H_ref say which GLI the
#: demonstrations hold there (:func:`gli_tolerance`), m
HAND_WINDOW_M = 0.02


def gli_tolerance(state_gli: np.ndarray, state_hand_distance_m: np.ndarray, w_ref: float,
                  hand_ref_m: float, window_m: float = HAND_WINDOW_M) -> float:
    """How near a target between the levels the GLI of the demonstrations comes at the hand
    distance asked: the
    smallest abs(gli - w_ref) over the states within ``window_m`` of H_ref (or over the
    states nearest it, if none is that near). The GLI cost's tolerance
    (:func:`~.klcontrol.quadratic_costs`): 0 (the paper's costs, to rounding) where the
    demonstrations hold w_ref at H_ref, as the kinematic ones do for any GLI; for a target
    between the physics levels (no settled band holds 2.2 at 0.45 m) the distance to the
    level the band can hold there, so that the hand cost, not a state partway through a
    plunge at another hand distance, decides the end."""
    hand_off = np.abs(np.asarray(state_hand_distance_m, dtype=float) - hand_ref_m)
    near = hand_off <= max(window_m, float(hand_off.min()))
    return float(np.abs(np.asarray(state_gli, dtype=float)[near] - w_ref).min())


def describe_target(w_ref: float, levels: dict) -> tuple[str, bool]:
    """Which measured level ``w_ref`` is nearest, and whether it lies between levels (more
    than 0.15 from each: no settled band is there)."""
    k = windings_at(w_ref, levels)
    level = levels[LEVEL_NAMES[k]]
    if level is None:
        return (f'w_ref {w_ref:.2f} is beyond the one-winding level {levels["single"]:.2f}: '
                'the demonstrations wind once only', True)
    between = abs(w_ref - level) > 0.15
    text = (f'w_ref {w_ref:.2f} is nearest the {("hooked", "one-winding", "two-winding")[k]} '
            f'level {level:.2f} ({w_ref - level:+.2f})')
    if between:
        text += (f'; it lies between the measured levels ({levels_text(levels)}), where no '
                 'settled band is: the planner counts every GLI as near w_ref as the '
                 'demonstrations come at H_ref as the target, so the hand holds H_ref and the '
                 'band ends at what they hold there (a level, or partway through a winding '
                 'where they pass w_ref at that hand distance)')
    return text, between


def reachable_hand_m(model, geom: SceneGeometry) -> tuple[float, float]:
    """The hand distances the policy of ``model`` can reach, m: its commands are convex
    combinations of the states' poses, so the hand distance stays between the states' least
    and largest (and a band shorter than ``geom``'s rest length is slack)."""
    hands = np.asarray(model.state_hand_distance_m, dtype=float)
    return max(geom.rest_length_m, float(hands.min())), float(hands.max())


class Controller:
    """Latent KL control of the right arm for one model.

    Parameters
    ----------
    model : the trainer's model (``klwind_ros.data.model_file.TrainedModel``): the HMM, the
        states' GLI and hand distance, the header (rate, scene, levels, demonstrated range).
    config : targets, costs, safety settings.
    kin : Baxter kinematics (for the object pose behind the measured GLI).
    left_q : the left arm's joints (7,), rad, for the hand axis of the hand-distance shift
        (default: ``config/poses.yaml``'s left_hold, where the mock and the teachers hold
        the tool; an error of a few degrees tilts the axis and changes the shift's hand
        distance by its cosine).

    Attributes
    ----------
    policy_ : the solved control problem.
    w_ref_ : the target GLI in force.
    solve_seconds_ : time of the last solve.
    untrusted_ : measurements refused so far (joint states and band polygons).
    restarts_ : times the policy was started again because the measured GLI stood for
        another winding count than the belief's (``gli_restart_s``).
    pushes_ : stalls left by following the policy's prediction since the last solve
        (``stall_push_s``).
    """

    def __init__(self, model, config: PlannerConfig = PlannerConfig(),
                 kin: BaxterKinematics | None = None, left_q=None) -> None:
        self.model = model
        self.kin = kin or BaxterKinematics()
        if left_q is None:
            from ...files import load_poses
            left_q = load_poses()['left_hold']
        self.left_q = np.asarray(left_q, dtype=float)
        self._directions = None
        self.limits: JointLimits = self.kin.arm_limits('right')
        self.geom: SceneGeometry = scene_from_dict(model.header['scene'])
        self.rate_hz = float(model.header['rate_hz'])
        self.hand_range_m = reachable_hand_m(model, self.geom)
        self.untrusted_ = 0
        self.restarts_ = 0
        # each state's winding count: the shift's gate (hand_shift_when_wound), the restart's
        # states (gli_restart_s)
        self._state_windings = np.array([windings_at(g, self.levels)
                                         for g in np.asarray(model.state_gli, dtype=float)])
        # the compiled GLI loaded now (about 0.5 s from numba's cache), not by the first band
        # polygon, which comes while the planner commands: a tick stalled that long is past
        # stale_timeout_s
        gli_warm_up()
        self.config: PlannerConfig | None = None
        self.retarget(config)

    @property
    def levels(self) -> dict:
        return self.model.levels

    def check(self, config: PlannerConfig) -> float:
        """The target GLI of ``config`` for this model; ValueError naming the parameter if
        the targets do not fit the model."""
        w_ref = target_gli(config, self.levels)
        self.step_ticks_for(config)
        check_diagonal(self.model.hmm, 'filter_sd_rad', config.filter_sd_rad)
        check_diagonal(self.model.hmm, 'hand_shift_max_m', config.hand_shift_max_m)
        lo, hi = self.hand_range_m
        if not lo <= config.H_ref <= hi:
            raise ValueError(f'parameter H_ref: {config.H_ref} m is outside the range the '
                             f'model can reach, [{lo:.3f}, {hi:.3f}] m (the hand distances of '
                             'its states)')
        return w_ref

    def step_ticks_for(self, config: PlannerConfig) -> int:
        """Model ticks per control tick for ``config``; ValueError naming control_rate_hz if
        the model rate is not a whole multiple of it."""
        if not config.control_rate_hz:
            return 1
        steps = self.rate_hz / config.control_rate_hz
        if steps < 1 or abs(steps - round(steps)) > 1e-9:
            raise ValueError(f'parameter control_rate_hz: {config.control_rate_hz:g} Hz does '
                             f'not divide the model rate {self.rate_hz:g} Hz')
        return int(round(steps))

    def _gli_tolerance(self, w_ref: float, config: PlannerConfig) -> float:
        """The GLI cost's tolerance: for a target between the measured levels, how near the
        demonstrations come to it at H_ref (:func:`gli_tolerance`); 0 for a target at a
        level (the paper's costs, unchanged)."""
        if not describe_target(w_ref, self.levels)[1]:
            return 0.0
        return gli_tolerance(self.model.state_gli, self.model.state_hand_distance_m, w_ref,
                             config.H_ref)

    @property
    def tick_hz(self) -> float:
        """Control ticks per second (the model rate unless control_rate_hz says less)."""
        return self.rate_hz / self.executor.step_ticks

    def retarget(self, config: PlannerConfig) -> None:
        """Check ``config``, solve its control problem and start again from the measured pose
        (the next tick's). On a ValueError nothing changes."""
        w_ref = self.check(config)
        t0 = time.perf_counter()
        q, g = quadratic_costs(self.model.state_hand_distance_m, self.model.state_gli,
                               config.H_ref, w_ref, config.weight_hand, config.weight_gli,
                               config.weight_gli_running, self._gli_tolerance(w_ref, config))
        self.policy_: KLPolicy = solve(self.model.hmm.transmat_, q, g, config.horizon,
                                       min(config.settle_ticks, config.horizon))
        # where the policy leads from each state: the hand-distance shift's reference
        self._expected_end_m = (self.policy_.expected_terminal(
            self.model.state_hand_distance_m) if config.hand_shift_max_m else None)
        self.solve_seconds_ = time.perf_counter() - t0
        self.config, self.w_ref_ = config, w_ref
        self.restart()

    def restart(self) -> None:
        """Start the solved policy again from its beginning (time index 0, a fresh belief)
        and the commands from the next measured pose, without solving again."""
        config = self.config
        step_ticks = self.step_ticks_for(config)
        shift = None
        if config.hand_shift_max_m:
            gate = None
            if config.hand_shift_when_wound:
                gate = self._state_windings == windings_at(self.w_ref_, self.levels)
            shift = HandShift(self.hand_directions(), self._expected_end_m, config.H_ref,
                              config.hand_shift_max_m, math.ceil(config.lookahead / step_ticks),
                              gate)
        settings = ExecutorSettings(
            lookahead=config.lookahead, gli_sigma=config.gli_sigma,
            observe_velocities=config.observe_velocities, step_ticks=step_ticks,
            filter_sd_rad=config.filter_sd_rad,
            precision_weighted=config.command_by_precision,
            stall_push_ticks=round(config.stall_push_s * self.rate_hz / step_ticks),
            stall_window_ticks=max(round(STALL_WINDOW_S * self.rate_hz / step_ticks), 1))
        self.executor = LatentExecutor(
            self.model.hmm, self.policy_, settings,
            state_gli=self.model.state_gli if config.gli_feedback else None, hand_shift=shift)
        self.limiter = self._make_limiter(config, self.tick_hz)
        self._mismatch_ticks = 0

    def _make_limiter(self, config: PlannerConfig, tick_hz: float) -> CommandLimiter:
        """A new limiter: its first command starts from the next measured pose."""
        return CommandLimiter(self.limits, config.velocity_scale, 1.0 / tick_hz,
                              config.servo_lag_s, config.servo_lag_margin_rad)

    def pause(self) -> None:
        """The measurements stopped (stale joint states): the next command starts from the
        measured pose, wherever the arm went meanwhile."""
        self.limiter.pause()

    @property
    def lag_restarts_(self) -> int:
        """Times the commands started again from the measured pose because the arm was
        further from the last command than it can lag (see :class:`CommandLimiter`)."""
        return self.limiter.restarts

    def hand_directions(self) -> np.ndarray:
        """The states' joint change per metre of hand distance (K, 7), made once."""
        if self._directions is None:
            self._directions = hand_directions(self.kin, self.model.hmm.means_[:, :7],
                                               self.left_q)
        return self._directions

    @property
    def hand_shift_m(self) -> float:
        """The hand-distance shift of the last command, m (0 without the shift)."""
        shift = getattr(getattr(self, 'executor', None), 'hand_shift', None)
        return 0.0 if shift is None else shift.shift_m

    # measurements -------------------------------------------------------------------------
    def trusted_joints(self, q, qdot) -> tuple[np.ndarray, np.ndarray] | None:
        """Right-arm positions and velocities (7,) as arrays, or None (counted) if they
        cannot be trusted: not seven finite values each. Missing velocities (None) are
        zeros."""
        q = np.asarray(q, dtype=float).reshape(-1)
        qdot = np.zeros(7) if qdot is None else np.asarray(qdot, dtype=float).reshape(-1)
        if q.shape != (7,) or qdot.shape != (7,) or not (np.all(np.isfinite(q))
                                                         and np.all(np.isfinite(qdot))):
            self.untrusted_ += 1
            return None
        return q, qdot

    def object_polyline(self, q) -> np.ndarray:
        """The object polyline (rod_segments + 1, 3) at right-arm joints ``q``."""
        pose, = self.kin.frame_poses(['right_gripper'], right=q)
        return rod_polyline(pose, self.geom)

    def measure_gli(self, band, q) -> float | None:
        """GLI of a measured band polygon (n, 3) with the object at right-arm joints ``q``;
        None (counted, unless there is no polygon at all) for a polygon that cannot be
        trusted (fewer than 3 vertices, or non-finite ones) or joints that cannot."""
        if band is None:
            return None
        band = np.asarray(band, dtype=float)
        q = np.asarray(q, dtype=float).reshape(-1)
        if band.ndim != 2 or band.shape[1] != 3 or len(band) < 3 \
                or not np.all(np.isfinite(band)) or q.shape != (7,) \
                or not np.all(np.isfinite(q)):
            self.untrusted_ += 1
            return None
        value = gli_of(band, self.object_polyline(q), closed_a=True)
        return value if np.isfinite(value) else None

    # control ------------------------------------------------------------------------------
    @property
    def pushes_(self) -> int:
        """Stalls left by following the policy's prediction (``stall_push_s``)."""
        return self.executor.pushes_

    @property
    def t(self) -> int:
        """Ticks of the horizon done (the policy's time index)."""
        return self.executor.t

    def tick(self, q, qdot=None, gli: float | None = None) -> np.ndarray | None:
        """One control tick: the command (7,), rad, for the measured right-arm positions
        ``q`` and velocities ``qdot`` (rad/s) and the measured GLI (None: none measured);
        None when the measurement cannot be trusted (publish nothing: the arm holds)."""
        joints = self.trusted_joints(q, qdot)
        if joints is None:
            return None
        q, qdot = joints
        if gli is not None and not np.isfinite(gli):
            gli = None
        self.limiter.follow(q)
        if gli is not None and self.config.gli_feedback and self.config.gli_restart_s:
            self._watch_windings(gli)
        if self.executor.t < self.policy_.horizon:
            self.executor.update(np.r_[q, qdot], gli)
            return self.limiter(self.executor.command()).copy()
        return self.limiter.last.copy()

    def _watch_windings(self, gli: float) -> None:
        """Start the policy again once the measured GLI has stood for another winding count
        than the belief's for ``gli_restart_s``: the filter alone cannot follow a band that
        came unwound where every demonstration was wound (the joints outweigh the GLI, and no
        state has that pose at that count; docs/findings.md, "A band pulled unwound"). The
        restart's prior is the start distribution over the states at the measured count (all
        of them, evenly, if none starts there); nothing happens while no state is at it."""
        if self.executor.belief is None:
            return
        seen = windings_at(gli, self.levels)
        self._mismatch_ticks = 0 if seen == windings_at(self.expected_gli(), self.levels) \
            else self._mismatch_ticks + 1
        if self._mismatch_ticks < max(round(self.config.gli_restart_s * self.tick_hz), 1):
            return
        at = self._state_windings == seen
        if not at.any():
            return
        prior = np.where(at, self.model.hmm.startprob_, 0.0)
        self.executor.restart(prior if prior.sum() > 0 else at.astype(float))
        self._mismatch_ticks = 0
        self.restarts_ += 1

    def expected_gli(self) -> float:
        """The GLI the belief expects (for telemetry without a band polygon)."""
        return self.executor.expected(self.model.state_gli)

    def cost_to_go(self) -> float:
        return self.executor.cost_to_go()
