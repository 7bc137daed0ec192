"""The online side of latent KL control: belief filtering and position commands.

Each control tick (at the model rate) with a new observation y_t (right-arm positions and
velocities, 14):

1. Filter the latent belief with the *controlled* transitions the last command assumed:
   b_t proportional to (u_{t-1}^T b_{t-1}) * N(q_t | mu_k, Sigma_k), in the log domain, with
   the marginal density of the joint positions q_t. Velocities are left out by default: a
   position servo tracking these commands does not move with the teacher's speed profile
   (it lags, and the lookahead below speeds it up), so its velocities are evidence against
   the very states it is passing through. With them, the belief jumped to a neighbouring
   branch of the demonstrations near the start, and the arm wound at the hand distance of
   that branch (docs/findings.md; test_simulation keeps it as a test). The
   first tick uses a uniform prior, since the robot may start anywhere the demonstrations
   went, not only where they started. With live GLI feedback (a measured GLI w_t from the
   band polygon), the filter also weighs each state by N(w_t | gli_k, gli_sigma^2), where
   gli_k is the state's expected GLI. Joint observations alone cannot tell the hooked band
   from one wound once, since both happen in the same pose: the GLI is history.
2. Command the expected joint positions ``lookahead`` ticks ahead under the policy:
   q_cmd = (b_t u_t^h) mu[:, :7]. Why this rule: a position-controlled arm (Baxter's
   POSITION_MODE, the mock's servo) tracks a target with a lag of about its time constant,
   so a target h ticks ahead, with h about the lag times the rate, makes the arm move at the
   demonstrated speed. The paper's latent KL source commands tau = K (y_u - y_p) for torque
   control; for position control the expected position under control is the direct
   analogue, and it is a convex combination of demonstrated poses.
   Weighed by precision (``precision_weighted``, the planner's default): each joint of each
   state counts with the state's predicted mass over its variance for that joint,
   q_cmd = sum_k a_k mu_k / var_k / sum_k a_k / var_k. Why: EM leaves a few wide states
   (70 mrad where the rest are 5) that gather the poses of several demonstrations; their
   means lie where no demonstration went, and where the prediction passes through one
   behind the arm the expected pose stands at the arm's own pose, a fixed point
   (docs/findings.md, the precision-weighted command). With equal spreads the two rules
   are the same.
3. Make it safe (:class:`CommandLimiter`): inside the URDF limits, no joint faster than its
   velocity limit times ``velocity_scale``, starting from the measured pose, and from it
   again whenever the arm is further from the last command than a following servo can lag.

4. A stall's way out (``stall_push_ticks``; on in the planner's defaults): the command is an
   average over the states the policy may reach, and where those lie ahead of and behind the
   arm (a mesh of nearly still states where the demonstrations' rolls end at different
   angles) the average is the arm's own pose, by mass or by precision: the arm stands, the
   filter keeps the belief where it was, and the command stays (docs/findings.md, the
   precision-weighted command). Once the command has stayed within
   ``STALL_RANGE_RAD`` for ``stall_window_ticks`` while the belief's states expect a joint
   to move faster than ``STALL_SPEED_RAD_S``, the filter leaves the joints out for
   ``stall_push_ticks``: the belief follows the policy's own prediction (weighed by the
   measured GLI, if any), the command with it, and the arm leaves the fixed point; then the
   joints count again.

After the horizon the executor holds its last command.
"""
from __future__ import annotations

import dataclasses
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..learning.hmm import SparseGaussianHMM
from ..robot.kinematics import JointLimits
from . import kernels
from .hand_shift import HandShift
from .klcontrol import KLPolicy


@dataclass
class CommandLimiter:
    """Clamp commands into the limits and to a per-tick step of velocity_scale * vmax * dt,
    measured from the previous command, or from the measured pose whenever the arm is not
    where the commands left it (:meth:`follow`). A non-finite target joint holds where it
    was; ``clamped`` counts the commands that were changed, ``restarts`` the times the
    commands started again from the measured pose.

    The lag bound. A position servo with time constant tau, following commands that move a
    joint at most v = velocity_scale * vmax, lags them by at most v * tau (a first-order lag
    following a ramp: de/dt = v - e / tau, so e <= v * tau); the measurement it reports is
    older by its transport delay d, and the command it follows arrived a tick (dt) ago, so a
    servo that follows lies within v * (tau + d + dt) of the last command, plus the sensor's
    noise. ``lag_s`` is tau + d + dt, ``lag_margin_rad`` the noise and steady tracking
    error. An arm further away than that was moved by something else (by hand in zero-g
    mode, a push, a pause in the measurements while it drifted): continuing from the last
    command would command a pose the arm is not near, so the commands start again from the
    measured one. The margin must exceed the robot's steady tracking error (gravity on a
    compliant arm): below it every tick would restart from a sagging pose.
    """

    limits: JointLimits
    velocity_scale: float
    dt_s: float
    lag_s: float = 0.15
    lag_margin_rad: float = 0.05
    last: np.ndarray | None = None
    clamped: int = 0
    restarts: int = 0

    @property
    def step_rad(self) -> np.ndarray:
        """The largest change of each joint's command in one tick (7,), rad."""
        return self.limits.velocity * self.velocity_scale * self.dt_s

    @property
    def lag_bound_rad(self) -> np.ndarray:
        """How far (7,), rad, a servo following these commands can lie from the last one."""
        return self.limits.velocity * self.velocity_scale * self.lag_s + self.lag_margin_rad

    def start(self, measured: np.ndarray) -> None:
        self.last = self.limits.clip(np.asarray(measured, dtype=float))

    def pause(self) -> None:
        """The measurements stopped: the next command starts from the measured pose."""
        self.last = None

    def follow(self, measured: np.ndarray) -> bool:
        """Take the measured pose (7,): start from it if there is no last command (the first
        tick, or after :meth:`pause`) or if it lies beyond :attr:`lag_bound_rad` of the last
        one. Returns whether the commands started again after a lag (counted)."""
        measured = self.limits.clip(np.asarray(measured, dtype=float))
        if self.last is None:
            self.last = measured
            return False
        if np.any(np.abs(measured - self.last) > self.lag_bound_rad):
            self.last = measured
            self.restarts += 1
            return True
        return False

    def __call__(self, target: np.ndarray) -> np.ndarray:
        if self.last is None:
            raise RuntimeError('CommandLimiter.start(measured) first')
        target = np.asarray(target, dtype=float)
        if not np.all(np.isfinite(target)):       # never pass a NaN on: hold that joint
            target = np.where(np.isfinite(target), target, self.last)
        step = self.step_rad
        cmd = self.limits.clip(np.clip(target, self.last - step, self.last + step))
        if not np.allclose(cmd, target, rtol=0, atol=1e-12):
            self.clamped += 1
        self.last = cmd
        return cmd


POSITIONS = 7   # the observation's first 7 features: right-arm joint positions, rad
#: a stall: every joint's command within this range over the window, rad, ...
STALL_RANGE_RAD = 2e-3
#: ... while the belief's states expect some joint faster than this, rad/s (a demonstrated
#: hold expects about 0; the stalls measured expected 0.6 to 0.8)
STALL_SPEED_RAD_S = 0.2


def check_diagonal(hmm: SparseGaussianHMM, name: str, value: float) -> None:
    """ValueError naming the parameter if setting ``name`` cannot apply to the model: the
    filter's measurement spread (filter_sd_rad) and the hand-distance shift
    (hand_shift_max_m) change the joint positions' diagonal density per state, so a model
    with full covariances must have them 0."""
    if value and hmm.covariance_type != 'diag':
        raise ValueError(f'parameter {name}: needs a model with diagonal covariances '
                         '(this one has full ones); set it to 0')


@dataclass(frozen=True)
class ExecutorSettings:
    """The executor's settings (:class:`LatentExecutor` says what each does)."""

    lookahead: int = 5
    gli_sigma: float = 0.1
    observe_velocities: bool = False
    step_ticks: int = 1
    filter_sd_rad: float = 0.0
    stall_push_ticks: int = 0
    stall_window_ticks: int = 20
    precision_weighted: bool = False


class LatentExecutor:
    """Belief filter and command rule for a solved :class:`KLPolicy`.

    Parameters
    ----------
    hmm : the trained HMM (its transitions are the policy's free dynamics).
    policy : the solved control problem.
    settings : :class:`ExecutorSettings` (default: its defaults); single fields may also be
        given by name (``lookahead=3``), on top of ``settings``.
    state_gli : (K,) expected GLI per state, for the GLI feedback (None: no GLI feedback).
    hand_shift : the hand-distance shift of the states' joint positions
        (:mod:`.hand_shift`; None: none, the paper's command rule).

    The settings:

    lookahead : ticks ahead the command looks (h above).
    gli_sigma : standard deviation of the measured GLI around a state's GLI.
    observe_velocities : filter with the joint velocities too (default: positions only).
    step_ticks : model ticks per control tick (1: the controller ticks at the model rate).
    filter_sd_rad : measurement spread added to each state's joint-position spread in the
        filter, rad (diagonal covariances; observed velocities keep theirs). The states'
        spread is the demonstrations' (down to the trainer's floor, 5 mrad); a commanded arm
        also lags its command. Before a branch the arm then sits where only the earlier
        states explain it, the belief stays there and the command (an average over the
        branches ahead) stays too: a physics plunge stood still for 8 s, and in the kinematic
        world some demonstrations' branches were never taken (docs/findings.md, "The belief filter's spread").
    stall_push_ticks : control ticks the filter leaves the joints out once a stall is seen
        (0: never; see the module docstring, step 4).
    stall_window_ticks : control ticks the command must have stood still to be a stall.
    precision_weighted : weigh each predicted state's joint positions in the command by its
        mass over its position variance, joint by joint (false: by the mass alone, the
        expected pose; the module docstring, step 2).

    Attributes
    ----------
    pushes_ : stalls seen (each followed by ``stall_push_ticks`` of the policy's prediction).
    """

    def __init__(self, hmm: SparseGaussianHMM, policy: KLPolicy,
                 settings: ExecutorSettings | None = None, *,
                 state_gli: np.ndarray | None = None, hand_shift: HandShift | None = None,
                 **changes) -> None:
        s = dataclasses.replace(settings or ExecutorSettings(), **changes)
        self.settings = s
        self.hmm = hmm
        self.policy = policy
        self.lookahead = max(int(s.lookahead), 1)
        self.state_gli = None if state_gli is None else np.asarray(state_gli, dtype=float)
        self.gli_sigma = s.gli_sigma
        self.observe_velocities = bool(s.observe_velocities)
        self.step_ticks = max(int(s.step_ticks), 1)
        filter_sd_rad = s.filter_sd_rad
        self._diag_model = None
        check_diagonal(hmm, 'filter_sd_rad', filter_sd_rad)
        if hand_shift is not None:
            check_diagonal(hmm, 'hand_shift_max_m', hand_shift.max_m)
        self.hand_shift = hand_shift
        if hmm.covariance_type == 'diag':
            # the observed features' density, precomputed (the filter runs every tick), with
            # the measurement spread added to the positions'
            dims = 2 * POSITIONS if self.observe_velocities else POSITIONS
            var = hmm.covars_[:, :dims].copy()
            var[:, :POSITIONS] += float(filter_sd_rad) ** 2
            self._diag_model = (hmm.means_[:, :dims].copy(), 1.0 / var,
                                -0.5 * (dims * np.log(2 * np.pi) + np.log(var).sum(axis=1)))
        self.belief: np.ndarray | None = None
        self._v_next = None             # v_t+1 of the last command's policy step
        self._prior = None              # and its prediction u_t^T b_t for the next update
        self._prior_of = None           # (the belief that prediction was made from)
        self.t = 0
        self.stall_push_ticks = max(int(s.stall_push_ticks), 0)
        self.stall_window_ticks = max(int(s.stall_window_ticks), 1)
        # the last commands, while they may be a stall
        self._recent: deque = deque(maxlen=self.stall_window_ticks)
        self._push_left = 0
        self.pushes_ = 0
        self.precision_weighted = bool(s.precision_weighted)
        var = hmm.covars_ if hmm.covariance_type == 'diag' else \
            np.diagonal(hmm.covars_, axis1=1, axis2=2)
        self._position_precision = 1.0 / var[:, :POSITIONS]

    def restart(self, prior: np.ndarray) -> None:
        """Start the policy again: time index 0, and ``prior`` (K,), normalised, as the next
        update's prediction in place of the controlled chain's (the filter then weighs it
        with the observation as usual)."""
        prior = np.asarray(prior, dtype=float)
        self.t = 0
        self._prior = prior / prior.sum()
        self._prior_of = self.belief
        self._recent.clear()
        self._push_left = 0

    def _log_likelihood(self, y: np.ndarray) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        if self._diag_model is not None:
            mu, prec, const = self._diag_model
            return const - 0.5 * (((y[:mu.shape[1]] - mu) ** 2) * prec).sum(axis=1)
        if self.observe_velocities:
            return self.hmm.log_emission(y[None, :])[0]
        return self.hmm.log_emission(y[None, :POSITIONS], dims=range(POSITIONS))[0]

    def update(self, y: np.ndarray, gli: float | None = None) -> np.ndarray:
        """Filter the belief with observation y (14,) and, if given and the executor has the
        states' GLI, the measured GLI; returns the belief (K,)."""
        use_gli = gli is not None and self.state_gli is not None and np.isfinite(gli)
        if self._push_left and self.belief is not None:
            return self._follow_policy(gli if use_gli else None)
        if self._diag_model is not None:
            # the same filter step compiled (kernels.filter_step): a tenth of the numpy
            # version's time, which was most of the tick (test_klcontrol checks they agree)
            prior = self._prediction()
            mu, prec, const = self._diag_model
            shift = 0.0 if self.hand_shift is None else self.hand_shift.filter_shift_m()
            if shift:
                mu = mu.copy()
                mu[:, :POSITIONS] += shift * self.hand_shift.directions
            y = np.asarray(y, dtype=float)[:mu.shape[1]]
            belief = np.empty(len(const))
            kernels.filter_step(mu, prec, const, y, belief if prior is None else prior,
                                prior is not None,
                                self.state_gli if use_gli else const,
                                float(gli) if use_gli else 0.0, float(self.gli_sigma),
                                use_gli, belief)
            self.belief = belief
            return belief
        return self._update_numpy(y, gli if use_gli else None)

    def _update_numpy(self, y: np.ndarray, gli: float | None) -> np.ndarray:
        """The filter step in numpy (full covariances; and the reference of filter_step)."""
        ll = self._log_likelihood(y)
        if gli is not None and self.state_gli is not None and np.isfinite(gli):
            ll = ll + self._gli_log_likelihood(gli)
        predicted = self._prediction()
        if predicted is None:
            prior = np.zeros_like(ll)
        else:
            with np.errstate(divide='ignore'):
                prior = np.log(predicted)
        la = prior + ll
        top = la.max()
        if not np.isfinite(top):          # the controlled chain cannot explain y: restart
            la, top = ll, ll.max()
        b = np.exp(la - top)
        self.belief = b / b.sum()
        return self.belief

    def _gli_log_likelihood(self, gli: float) -> np.ndarray:
        """log N(gli | the states' GLI, gli_sigma^2) per state, up to a constant (K,)."""
        return -0.5 * ((gli - self.state_gli) / self.gli_sigma) ** 2

    def _follow_policy(self, gli: float | None) -> np.ndarray:
        """The filter step of a stall's way out: the policy's prediction, weighed by the
        measured GLI only (the joints left out)."""
        self._push_left -= 1
        belief = self._prediction().copy()
        if gli is not None:
            weighed = belief * np.exp(self._gli_log_likelihood(gli))
            if weighed.sum() > 0:
                belief = weighed
        self.belief = belief / belief.sum()
        return self.belief

    def _watch_stall(self, command: np.ndarray) -> None:
        """Start a stall's way out once the command has stood still for the window while
        the belief's states expect motion (module docstring, step 4)."""
        speed = np.abs(self.belief @ self.hmm.means_[:, POSITIONS:2 * POSITIONS]).max() \
            if self.hmm.means_.shape[1] >= 2 * POSITIONS else 0.0
        if self._push_left or speed <= STALL_SPEED_RAD_S:
            self._recent.clear()
            return
        self._recent.append(command)
        if len(self._recent) == self.stall_window_ticks and \
                np.ptp(np.asarray(self._recent), axis=0).max() < STALL_RANGE_RAD:
            self._push_left = self.stall_push_ticks
            self._recent.clear()
            self.pushes_ += 1

    def _prediction(self) -> np.ndarray | None:
        """The filter's prior for this update, b u_t (None before the first update); made
        here when the belief was updated twice without a command between."""
        if self.belief is None:
            return None
        if self._prior_of is not self.belief:
            self._push(self.belief, 1)
        return self._prior

    def _push(self, belief: np.ndarray, steps: int) -> np.ndarray:
        """b u_t^steps under the last command's policy step; keeps b u_t^step_ticks, the
        prediction for the next update (one control tick on)."""
        p = self.policy.transmat
        self._prior, ahead = np.empty(len(belief)), np.empty(len(belief))
        kernels.lookahead(p.indptr, p.indices, p.data, self.policy.log_p, self._v_next,
                          belief, steps, self.step_ticks, self._prior, ahead)
        self._prior_of = belief
        return ahead

    def command(self) -> np.ndarray:
        """Expected right-arm positions ``lookahead`` ticks ahead under the policy (7,), and
        advance the time index by ``step_ticks`` (the model ticks of one control tick). With
        the hand-distance shift, of the states' shifted positions."""
        t = min(max(self.t, 0), self.policy.horizon - 1)
        self._v_next = self.policy.value[t + 1]
        ahead = self._push(self.belief, self.lookahead)
        if self.precision_weighted:
            weight = ahead[:, None] * self._position_precision
            command = (weight * self.hmm.means_[:, :POSITIONS]).sum(axis=0) / weight.sum(axis=0)
        else:
            command = ahead @ self.hmm.means_[:, :POSITIONS]
        if self.hand_shift is not None:
            shift = self.hand_shift.command_shift_m(self.belief, self.t)
            command = command + shift * (ahead @ self.hand_shift.directions)
        if self.stall_push_ticks:
            self._watch_stall(command)
        self.t = min(self.t + self.step_ticks, self.policy.horizon)
        return command

    def expected(self, feature: np.ndarray) -> float:
        """Expectation of a per-state feature (K,) under the current belief."""
        return float(self.belief @ feature)

    def cost_to_go(self) -> float:
        """Expected cost-to-go under the belief at the current time index."""
        v = self.policy.value[min(self.t, self.policy.horizon)]
        finite = np.isfinite(v)
        return float(self.belief[finite] @ v[finite]) if finite.any() else float('inf')
