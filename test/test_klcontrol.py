"""Latent KL control (core): log domain vs plain, sparsity, terminal cost, safety limiter."""
import numpy as np
import pytest
import scipy.sparse as sp

from klwind_ros.core.control.executor import CommandLimiter, LatentExecutor
from klwind_ros.core.control.klcontrol import quadratic_costs, solve
from klwind_ros.core.learning.hmm import SparseGaussianHMM
from klwind_ros.core.robot.kinematics import BaxterKinematics


def solve_plain(transmat, running_cost, terminal_cost, horizon: int) -> np.ndarray:
    """Reference, independent of the log domain: the linear Bellman equation
    z_t = exp(-q) P z_{t+1} in the plain domain, returning v = -log z (T + 1, K). Underflows
    for large problems."""
    p = np.asarray(sp.csr_matrix(transmat).toarray())
    z = np.empty((horizon + 1, p.shape[0]))
    z[horizon] = np.exp(-np.asarray(terminal_cost, dtype=float))
    for t in range(horizon - 1, -1, -1):
        z[t] = np.exp(-np.asarray(running_cost, dtype=float)) * (p @ z[t + 1])
    with np.errstate(divide='ignore'):
        return -np.log(z)


def random_sparse_chain(rng, k=25, per_row=4):
    rows, cols = [], []
    for i in range(k):
        succ = rng.choice(k, size=per_row, replace=False)
        succ = np.union1d(succ, [i, (i + 1) % k])
        rows += [i] * len(succ)
        cols += succ.tolist()
    data = rng.uniform(0.1, 1.0, size=len(rows))
    p = sp.csr_matrix((data, (rows, cols)), shape=(k, k))
    return sp.diags(1.0 / np.asarray(p.sum(axis=1)).ravel()) @ p


def test_log_domain_equals_plain_domain():
    rng = np.random.default_rng(0)
    p = random_sparse_chain(rng)
    q, g = rng.uniform(0, 0.5, 25), rng.uniform(0, 3, 25)
    policy = solve(p, q, g, horizon=40)
    np.testing.assert_allclose(policy.value, solve_plain(p, q, g, 40), rtol=1e-10)
    np.testing.assert_allclose(np.exp(-policy.value)[0],
                               np.exp(-solve_plain(p, q, g, 40)[0]), rtol=1e-10)


def test_large_problem_does_not_underflow():
    rng = np.random.default_rng(1)
    p = random_sparse_chain(rng, k=300)
    q, g = rng.uniform(0, 5, 300), rng.uniform(0, 50, 300)
    policy = solve(p, q, g, horizon=1000)
    assert np.all(np.isfinite(policy.value))
    assert np.all(np.exp(-policy.value)[0] == 0)        # plain z would have underflowed


def test_policy_only_uses_allowed_transitions():
    rng = np.random.default_rng(2)
    p = sp.csr_matrix(random_sparse_chain(rng))
    policy = solve(p, rng.uniform(0, 1, 25), rng.uniform(0, 4, 25), horizon=20)
    for t in (0, 7, 19):
        u = policy.transition(t)
        np.testing.assert_array_equal(u.indices, p.indices)
        np.testing.assert_array_equal(u.indptr, p.indptr)
        assert np.all(u.data > 0)
        np.testing.assert_allclose(np.asarray(u.sum(axis=1)).ravel(), 1.0)


def test_terminal_cost_moves_probability_toward_cheap_states():
    rng = np.random.default_rng(3)
    p = random_sparse_chain(rng)
    g = rng.uniform(0, 4, 25)
    policy = solve(p, np.zeros(25), g, horizon=15)
    free = controlled = np.full(25, 1 / 25)
    for t in range(15):
        free = p.T @ free
        controlled = policy.transition(t).T @ controlled
    assert controlled @ g < free @ g - 0.3
    # the cheapest reachable state gains probability
    assert controlled[np.argmin(g)] > free[np.argmin(g)]


def test_states_with_no_finite_cost_to_go():
    p = sp.csr_matrix(np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.0, 0.0, 1.0]]))
    g = np.array([0.0, 1.0, np.inf])                     # state 2 is forbidden at the end
    policy = solve(p, np.zeros(3), g, horizon=5)
    assert np.isinf(policy.value[:, 2]).all() and np.isfinite(policy.value[:, :2]).all()
    u = policy.transition(0).toarray()
    assert not np.any(np.isnan(u))
    np.testing.assert_allclose(u[2], [0.0, 0.0, 1.0])    # no better choice: free dynamics
    assert u[1, 2] == 0.0                                 # never into the forbidden state
    with pytest.raises(ValueError, match='NaN'):
        solve(p, np.zeros(3), np.array([0.0, np.nan, 0.0]), horizon=5)


def test_quadratic_costs():
    q, g = quadratic_costs([0.2, 0.35], [2.0, 3.0], 0.35, 2.9, 10.0, 2.0)
    np.testing.assert_allclose(q, [10 * 0.15 ** 2, 0.0])
    np.testing.assert_allclose(g, [2 * 0.81, 2 * 0.01])
    q, g = quadratic_costs([0.2, 0.35], [2.0, 3.0], 0.35, 2.9, 10.0, 2.0, 0.5)
    np.testing.assert_allclose(q, [10 * 0.15 ** 2 + 0.5 * 0.81, 0.5 * 0.01])
    np.testing.assert_allclose(g, [2 * 0.81, 2 * 0.01])
    # a tolerance: every state within 0.5 of w_ref costs nothing, the rest 0.25 less
    q, g = quadratic_costs([0.2, 0.35], [2.0, 3.0], 0.35, 2.9, 10.0, 2.0, 0.5, 0.5)
    np.testing.assert_allclose(q, [10 * 0.15 ** 2 + 0.5 * 0.56, 0.0])
    np.testing.assert_allclose(g, [2 * 0.56, 0.0])


def test_the_gli_tolerance_is_how_near_the_states_at_h_ref_come_to_w_ref():
    """States at 0.45 m hold only the levels 1.84 and 2.81 (the physics demonstrations after
    their winding); states partway through a winding (2.2) lie at 0.23 m only. For w_ref 2.2
    the tolerance at 0.45 m is the distance to the nearer level; at 0.23 m, or for a target
    at a level, nothing; where no state lies within the window, the nearest states count."""
    from klwind_ros.core.control.controller import gli_tolerance
    gli = np.array([0.84, 1.84, 2.81, 2.2, 1.84, 2.81])
    hand = np.array([0.30, 0.45, 0.45, 0.23, 0.20, 0.20])
    assert gli_tolerance(gli, hand, 2.2, 0.45) == pytest.approx(0.36)
    assert gli_tolerance(gli, hand, 2.2, 0.24) == 0.0
    assert gli_tolerance(gli, hand, 1.84, 0.45) == 0.0
    assert gli_tolerance(gli, hand, 2.5, 0.60) == pytest.approx(0.31)   # nearest: 0.45 m


def test_a_running_gli_cost_moves_the_winding_early():
    """Two states, 'hooked' (free to stay, no hand cost) and 'wound' (absorbing): with the GLI
    cost only at the end (and over the settle) the policy at t = 0 leaves as the free dynamics
    do, since there is time enough; with a running GLI cost it leaves at once, and the chance
    of being wound after 20 of 200 ticks goes from about the free dynamics' 0.2 to 0.9."""
    p = sp.csr_matrix(np.array([[0.99, 0.01], [0.0, 1.0]]))
    hand, gli = [0.30, 0.30], [0.84, 1.83]
    wound_after = []
    for running in (0.0, 0.1):
        q, g = quadratic_costs(hand, gli, 0.30, 1.83, 50.0, 2000.0, running)
        policy = solve(p, q, g, horizon=200, settle=50)
        b = np.array([1.0, 0.0])
        for t in range(20):
            b = b @ policy.transition(t).toarray()
        wound_after.append(b[1])
    assert wound_after[0] < 0.3 and wound_after[1] > 0.8, wound_after


def test_limiter_keeps_random_commands_safe():
    """Randomised: limits, speed, first command from the measured pose."""
    limits = BaxterKinematics().arm_limits('right')
    rng = np.random.default_rng(4)
    dt, scale = 0.01, 0.5
    for _ in range(20):
        measured = rng.uniform(limits.lower, limits.upper)
        limiter = CommandLimiter(limits, scale, dt)
        limiter.start(measured)
        previous = measured
        for k in range(50):
            target = rng.uniform(limits.lower - 1, limits.upper + 1)
            cmd = limiter(target)
            assert np.all(limits.contains(cmd))
            assert np.all(np.abs(cmd - previous) <= limits.velocity * scale * dt + 1e-12)
            previous = cmd
    assert limiter.clamped > 0


def servo_loop(ex: LatentExecutor, y0: np.ndarray, ticks: int) -> np.ndarray:
    """The first joint's commands of ``ex`` over ``ticks`` with a perfect position servo
    (the measured pose is the last command), from the observation ``y0`` (14,)."""
    y = np.asarray(y0, dtype=float).copy()
    commands = []
    for _ in range(ticks):
        ex.update(y)
        y[0] = ex.command()[0]
        commands.append(y[0])
    return np.asarray(commands)


def _line_chain(k: int = 30):
    """k states along a line (the first joint 0 to 1 rad), each staying or stepping on with
    0.5, one spread for all, the terminal cost at the far end."""
    p = sp.diags([np.full(k, 0.5), np.full(k - 1, 0.5)], [0, 1]).tolil()
    p[k - 1, k - 1] = 1.0
    p = sp.csr_matrix(p)
    means = np.zeros((k, 14))
    means[:, 0] = np.linspace(0, 1, k)
    hmm = SparseGaussianHMM(k).set_params(np.full(k, 1 / k), p, means, np.full((k, 14), 1e-3))
    return hmm, solve(p, np.zeros(k), 50 * (np.arange(k) - (k - 1)) ** 2 / k ** 2, horizon=100)


def test_executor_commands_follow_the_controlled_chain():
    """A 1-D chain of states along a line: with the terminal cost at the far end the command
    moves toward it, step by step."""
    hmm, policy = _line_chain()
    commands = servo_loop(LatentExecutor(hmm, policy, lookahead=3), hmm.means_[0], 60)
    assert np.all(np.diff(commands) >= -1e-9)
    assert commands[-1] > 0.9


def test_executor_filters_on_positions_unless_told_otherwise():
    """The position-only filter equals the HMM's marginal density of the first 7 features,
    and ignores the velocities; with observe_velocities it uses all 14."""
    rng = np.random.default_rng(4)
    k = 12
    p = sp.csr_matrix(rng.dirichlet(np.ones(k), size=k))
    means, covars = rng.normal(size=(k, 14)), rng.uniform(0.1, 1.0, size=(k, 14))
    hmm = SparseGaussianHMM(k).set_params(np.full(k, 1 / k), p, means, covars)
    policy = solve(p, np.zeros(k), np.zeros(k), horizon=5)
    y = rng.normal(size=14)
    positions = LatentExecutor(hmm, policy)._log_likelihood(y)
    np.testing.assert_allclose(positions, hmm.log_emission(y[None, :7], dims=range(7))[0],
                               rtol=1e-12)
    y2 = y.copy()
    y2[7:] += 5.0
    np.testing.assert_array_equal(LatentExecutor(hmm, policy)._log_likelihood(y2), positions)
    both = LatentExecutor(hmm, policy, observe_velocities=True)._log_likelihood(y)
    np.testing.assert_allclose(both, hmm.log_emission(y[None, :])[0], rtol=1e-12)


def test_filter_sd_widens_the_position_likelihood():
    """filter_sd_rad adds sd^2 to each state's position variance (an independent Gaussian
    log-density here), with or without the velocities observed (theirs stay); a model with
    full covariances refuses it."""
    from scipy.stats import norm
    rng = np.random.default_rng(5)
    k, sd = 9, 0.02
    p = sp.csr_matrix(rng.dirichlet(np.ones(k), size=k))
    means, covars = rng.normal(size=(k, 14)), rng.uniform(1e-5, 1e-3, size=(k, 14))
    hmm = SparseGaussianHMM(k).set_params(np.full(k, 1 / k), p, means, covars)
    policy = solve(p, np.zeros(k), np.zeros(k), horizon=5)
    y = means[3] + 0.01
    positions = norm.logpdf(y[:7], means[:, :7], np.sqrt(covars[:, :7] + sd ** 2)).sum(axis=1)
    got = LatentExecutor(hmm, policy, filter_sd_rad=sd)._log_likelihood(y)
    np.testing.assert_allclose(got, positions, rtol=1e-12)
    assert not np.allclose(LatentExecutor(hmm, policy)._log_likelihood(y), positions)
    velocities = norm.logpdf(y[7:], means[:, 7:], np.sqrt(covars[:, 7:])).sum(axis=1)
    both = LatentExecutor(hmm, policy, observe_velocities=True,
                          filter_sd_rad=sd)._log_likelihood(y)
    np.testing.assert_allclose(both, positions + velocities, rtol=1e-12)
    full = SparseGaussianHMM(k, covariance_type='full').set_params(
        np.full(k, 1 / k), p, means, np.stack([np.diag(c) for c in covars]))
    LatentExecutor(full, policy)            # 0: fine
    with pytest.raises(ValueError, match='filter_sd_rad'):
        LatentExecutor(full, policy, filter_sd_rad=sd)
    from klwind_ros.core.control.hand_shift import HandShift
    shift = HandShift(np.ones((k, 7)), np.zeros((6, k)), 0.3, max_m=0.05, lag=1)
    LatentExecutor(hmm, policy, hand_shift=shift)          # diagonal: fine
    with pytest.raises(ValueError, match='hand_shift_max_m'):
        LatentExecutor(full, policy, hand_shift=shift)


def test_settle_reaches_the_terminal_target_earlier():
    """With settle = S the terminal cost also runs over the last S steps: the policy gets to
    the low-cost end of a chain S steps earlier and stays; settle = 0 is the plain problem."""
    k, horizon = 30, 120
    p = sp.diags([np.full(k, 0.5), np.full(k - 1, 0.5)], [0, 1]).tolil()
    p[k - 1, k - 1] = 1.0
    p = sp.csr_matrix(p)
    g = 20.0 * (np.arange(k) - (k - 1)) ** 2 / k ** 2
    q = np.zeros(k)
    np.testing.assert_array_equal(solve(p, q, g, horizon, settle=0).value,
                                  solve(p, q, g, horizon).value)

    def expected_cost(policy, t_end):
        b = np.zeros(k)
        b[0] = 1.0
        for t in range(t_end):
            b = policy.transition(t).T @ b
        return b @ g

    plain, settled = solve(p, q, g, horizon), solve(p, q, g, horizon, settle=40)
    assert expected_cost(settled, horizon - 40) < 0.5 * expected_cost(plain, horizon - 40)
    with pytest.raises(ValueError, match='settle'):
        solve(p, q, g, horizon, settle=horizon + 1)


def test_the_backward_pass_over_a_range_no_float_holds():
    """kernels.backward carries exp(-v) as mantissa and binary exponent: against a plain
    log-sum-exp reference (scipy) where v spans 1e5 nats (exp(-v) underflows a float by
    far), with subnormal transitions, an unreachable state (every successor infinitely
    costly) and infinite costs. A kernel that lost the exponent, or the log guard, fails."""
    from scipy.special import logsumexp
    rng = np.random.default_rng(5)
    k = 40
    p = random_sparse_chain(rng, k=k).tolil()
    p[3, 4] = 1e-310                       # subnormal transitions, as EM leaves some
    p[7, 9] = 5e-320
    p = sp.csr_matrix(p)
    p = sp.csr_matrix(sp.diags(1.0 / np.asarray(p.sum(axis=1)).ravel()) @ p)
    p.sort_indices()
    q = rng.uniform(0, 3, k) * 10.0 ** rng.integers(0, 5, k)      # up to about 3e4 a step
    g = rng.uniform(0, 1e5, k)
    q[11] = np.inf                                                 # a forbidden state
    # a state whose only successor is forbidden is unreachable too
    p = p.tolil()
    p[12, :] = 0.0
    p[12, 11] = 1.0
    p = sp.csr_matrix(p)
    p.sort_indices()
    horizon, settle = 30, 5
    policy = solve(p, q, g, horizon, settle)
    dense = p.toarray()
    with np.errstate(divide='ignore'):
        log_p = np.log(dense)
    ref = np.empty((horizon + 1, k))
    ref[horizon] = g
    for t in range(horizon - 1, -1, -1):
        cost = q + g if t >= horizon - settle else q
        ref[t] = cost - logsumexp(log_p - ref[t + 1][None, :], axis=1)
    assert not np.isnan(policy.value).any()
    finite = np.isfinite(ref)
    assert np.array_equal(finite, np.isfinite(policy.value))
    assert not finite[:-1, 11].any() and not finite[:-2, 12].any()
    assert np.ptp(ref[finite]) > 5e4
    np.testing.assert_allclose(policy.value[finite], ref[finite], rtol=1e-12, atol=1e-9)


def test_the_extended_log_is_numpys_log_to_a_few_ulp():
    """kernels.neg_log_extended, the backward pass's last step (-(log m + e log 2) by a
    series, vectorised): against numpy's log over mantissas in [0.5, 1), exponents over the
    range the pass meets, and m = 0 (an unreachable state: +inf)."""
    from klwind_ros.core.control.kernels import neg_log_extended
    rng = np.random.default_rng(11)
    m = rng.uniform(0.5, 1.0, 200_000)
    m[:4] = [0.5, np.nextafter(1.0, 0.0), np.sqrt(0.5), 0.0]
    e = rng.integers(-500_000, 1100, m.size)
    e[:4] = [0, 0, 0, 7]
    with np.errstate(divide='ignore'):
        want = -(np.log(m) + e * np.log(2.0))
    got = m.copy()
    neg_log_extended(got, e)
    assert got[3] == np.inf and np.isfinite(got[4:]).all()
    np.testing.assert_allclose(got[4:], want[4:], rtol=1e-15, atol=1e-15)
    # the log of the mantissa alone (no exponent to hide it): within a few ulp
    alone = m[4:].copy()
    neg_log_extended(alone, np.zeros(alone.size, dtype=np.int64))
    assert np.abs(-alone - np.log(m[4:])).max() <= 4 * np.finfo(float).eps
    np.testing.assert_allclose(got[:3], want[:3], rtol=0, atol=1e-15)


@pytest.mark.parametrize('observe_velocities, with_gli', [(False, False), (False, True),
                                                          (True, True)])
def test_the_compiled_filter_step_is_the_numpy_one(observe_velocities, with_gli):
    """LatentExecutor.update runs kernels.filter_step for diagonal models: over a run of
    observations and commands (and two updates without a command between, and one far
    from every state), its beliefs equal the numpy step's (_update_numpy) to rounding; with
    a prior that rules out every state, both restart from the likelihood alone."""
    rng = np.random.default_rng(8)
    k = 30
    p = random_sparse_chain(rng, k=k)
    means, covars = rng.normal(size=(k, 14)), rng.uniform(0.05, 0.5, size=(k, 14))
    hmm = SparseGaussianHMM(k).set_params(np.full(k, 1 / k), p, means, covars)
    policy = solve(p, rng.uniform(0, 1, k), rng.uniform(0, 3, k), horizon=20)
    gli = rng.uniform(0, 3, k) if with_gli else None
    kwargs = dict(state_gli=gli, observe_velocities=observe_velocities, filter_sd_rad=0.05)
    fast, slow = LatentExecutor(hmm, policy, **kwargs), LatentExecutor(hmm, policy, **kwargs)
    observations = [means[i] + rng.normal(0, 0.2, 14) for i in range(12)]
    observations.insert(6, means[0] + 40.0)      # far from every state the chain allows
    for n, y in enumerate(observations):
        g = float(rng.uniform(0, 3)) if with_gli and n % 3 else None
        b_fast = fast.update(y, g)
        b_slow = slow._update_numpy(y, g)
        slow.belief = b_slow
        np.testing.assert_allclose(b_fast, b_slow, rtol=1e-9, atol=1e-300)
        assert abs(b_fast.sum() - 1.0) < 1e-12
        if n != 3:                               # n = 3: two updates without a command
            np.testing.assert_allclose(fast.command(), slow.command(), rtol=1e-12)
    fresh = LatentExecutor(hmm, policy, **kwargs)
    alone = fresh._update_numpy(observations[0], None)
    for executor in (fast, slow):
        executor._prior = np.zeros(k)
        executor._prior_of = executor.belief
    np.testing.assert_allclose(fast.update(observations[0]), alone, rtol=1e-9)
    np.testing.assert_allclose(slow._update_numpy(observations[0], None), alone, rtol=1e-9)


def test_the_lookahead_keeps_the_prediction_whole_and_the_command_exact():
    """kernels.lookahead drops, after the filter's prediction is taken, the mass below 1e-18
    of the largest from the pushes that only make the command: the prediction must be the
    full b u^1 (a state with a 1e-30 share may still win the next update), and the
    expected pose must equal the dense b u^n to rounding."""
    from klwind_ros.core.control import kernels
    rng = np.random.default_rng(12)
    k = 30
    p = random_sparse_chain(rng, k=k)
    p.sort_indices()
    policy = solve(p, rng.uniform(0, 1, k), rng.uniform(0, 3, k), horizon=20)
    belief = 10.0 ** -rng.uniform(20, 40, k)         # a wide filter's tail everywhere
    belief[[4, 5]] = [0.7, 0.3]
    belief /= belief.sum()
    steps, t = 15, 3
    prior, ahead = np.empty(k), np.empty(k)
    kernels.lookahead(p.indptr, p.indices, p.data, policy.log_p, policy.value[t + 1], belief,
                      steps, 1, prior, ahead)
    u = policy.transition(t).toarray()
    np.testing.assert_allclose(prior, belief @ u, rtol=1e-12, atol=0)
    assert (prior > 0).sum() == ((belief @ u) > 0).sum()      # the tail is kept there
    dense = belief @ np.linalg.matrix_power(u, steps)
    means = rng.normal(size=(k, 7))
    np.testing.assert_allclose(ahead @ means, dense @ means, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize('by_precision', [False, True])
def test_the_executors_command_is_its_formula(by_precision):
    """The command is a mu with a = b u_t^h: the belief pushed h steps through the
    controlled chain of the current time index, u_t(k'|k) proportional to
    P[k, k'] exp(-v_t+1(k')), computed here densely in numpy, at every tick of a run (not
    only at its start); weighed by precision, sum_k a_k mu_k / var_k / sum_k a_k / var_k,
    joint by joint (the states' variances drawn apart here, so the two rules differ)."""
    rng = np.random.default_rng(21)
    k, h = 30, 4
    p = random_sparse_chain(rng, k=k)
    means = rng.normal(size=(k, 14))
    covars = rng.uniform(0.05, 1.0, size=(k, 14))
    hmm = SparseGaussianHMM(k).set_params(np.full(k, 1 / k), p, means, covars)
    policy = solve(p, rng.uniform(0, 1, k), rng.uniform(0, 30, k), horizon=12)
    ex = LatentExecutor(hmm, policy, lookahead=h, precision_weighted=by_precision)
    dense = p.toarray()
    for tick in range(14):
        ex.update(means[rng.integers(k)] + rng.normal(scale=0.3, size=14))
        t = min(ex.t, policy.horizon - 1)
        u = dense * np.exp(-policy.value[t + 1])[None, :]
        u /= u.sum(axis=1, keepdims=True)
        a = ex.belief @ np.linalg.matrix_power(u, h)
        mean = a @ means[:, :7]
        weight = a[:, None] / covars[:, :7]
        want = (weight * means[:, :7]).sum(axis=0) / weight.sum(axis=0) if by_precision \
            else mean
        got = ex.command()
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12, err_msg=f'tick {tick}')
        if by_precision:
            assert np.abs(got - mean).max() > 1e-3      # the variances do change the command


def test_the_expected_end_is_the_policy_pushed_forward():
    """E[f(x_T) | x_t] from the kernel equals f pushed back through the policy's matrices,
    with a settle window and states that cannot reach a finite cost (free dynamics there)."""
    rng = np.random.default_rng(3)
    p = sp.lil_matrix(random_sparse_chain(rng, k=30))
    p[29, :] = 0
    p[29, 29] = 1.0                          # a trap whose cost is infinite
    p = sp.csr_matrix(p)
    q = rng.uniform(0, 0.5, 30)
    g = rng.uniform(0, 3, 30)
    g[29] = np.inf
    policy = solve(p, q, g, horizon=25, settle=5)
    feature = rng.uniform(-1, 1, 30)
    got = policy.expected_terminal(feature)
    assert np.all(np.isfinite(got))
    ref = feature.copy()
    np.testing.assert_array_equal(got[25], feature)
    for t in range(24, -1, -1):
        ref = policy.transition(t) @ ref
        np.testing.assert_allclose(got[t], ref, rtol=1e-12, atol=1e-14)
    assert got[0, 29] == feature[29]         # the trap keeps its own feature
    with pytest.raises(ValueError, match='finite'):
        policy.expected_terminal(np.full(30, np.nan))


def _stall_chain(n_chain: int = 30):
    """A state the arm is at (x 0, expecting +0.7 rad/s, the widest in position, so it
    explains every pose near 0 best), whose successors lie on both sides of it (two nearly
    still states at -0.03 and +0.02 rad, linked both ways) and lead on to a chain out to
    x 1 rad, where the terminal cost is lowest: the lookahead's average stays within 0.01 of
    the arm's pose, a fixed point (docs/findings.md, the precision-weighted
    command)."""
    k = 3 + n_chain
    p = sp.lil_matrix((k, k))
    p[0, 0], p[0, 1], p[0, 2] = 0.5, 0.25, 0.25
    for a, b in ((1, 2), (2, 1)):
        p[a, a], p[a, b], p[a, 3] = 0.65, 0.3, 0.05
    for i in range(3, k - 1):
        p[i, i], p[i, i + 1] = 0.5, 0.5
    p[k - 1, k - 1] = 1.0
    p = sp.csr_matrix(p)
    means = np.zeros((k, 14))
    means[:3, 0] = (0.0, -0.03, 0.02)
    means[3:, 0] = np.linspace(0.05, 1.0, n_chain)
    means[0, 7], means[3:, 7] = 0.7, 0.7
    covars = np.full((k, 14), 1e-6)
    covars[0, 0] = 1e-4
    hmm = SparseGaussianHMM(k).set_params(np.eye(k)[0], p, means, covars)
    g = 5 * (np.arange(k) - (k - 1)) ** 2 / k ** 2
    return hmm, solve(p, np.zeros(k), g, horizon=400)


@pytest.mark.parametrize('push_ticks', [0, 50])
def test_a_stall_is_left_by_following_the_policy(push_ticks):
    """Where the states ahead lie on both sides of the arm, the command (their average)
    stands where the arm is and the filter keeps the belief on the state that explains it:
    without the way out the arm never leaves; with it (stall_push_ticks) the belief follows
    the policy's prediction for a while, the arm follows the commands, and it reaches the
    chain's end."""
    hmm, policy = _stall_chain()
    ex = LatentExecutor(hmm, policy, lookahead=5, stall_push_ticks=push_ticks)
    commands = servo_loop(ex, hmm.means_[0], 300)
    if push_ticks:
        assert ex.pushes_ >= 1 and commands[-1] > 0.9
    else:
        assert ex.pushes_ == 0 and np.ptp(commands[20:]) < 1e-3 and abs(commands[-1]) < 0.05


def _hub_chain(n_chain: int = 30):
    """The stall measured on the physics models (docs/findings.md, the
    precision-weighted command): the arm at a sharp state A of a roll (x 0, 5 mrad), whose successor is a
    hub H, a wide state (70 mrad) behind the arm that the EM made of several
    demonstrations' poses; H leads to a sharp state B ahead (on to a chain out to x 1 rad,
    where the terminal cost is lowest) and to a sharp dead end C behind. The expected pose
    ahead is pulled behind the arm by the hub's mean, which no demonstration passed through."""
    k = 4 + n_chain
    p = sp.lil_matrix((k, k))
    p[0, 0], p[0, 1] = 0.65, 0.35
    p[1, 2], p[1, 3] = 0.5, 0.5
    p[2, 2], p[2, 4] = 0.5, 0.5
    p[3, 3], p[3, 1] = 0.9, 0.1
    for i in range(4, k - 1):
        p[i, i], p[i, i + 1] = 0.5, 0.5
    p[k - 1, k - 1] = 1.0
    p = sp.csr_matrix(p)
    means = np.zeros((k, 14))
    means[:4, 0] = (0.0, -0.06, 0.026, -0.1)
    means[4:, 0] = np.linspace(0.04, 1.0, n_chain)
    means[:4, 7] = (0.7, 0.65, 0.46, 0.4)
    means[4:, 7] = 0.7
    covars = np.full((k, 14), 0.005 ** 2)
    covars[1, 0], covars[3, 0] = 0.07 ** 2, 0.02 ** 2
    hmm = SparseGaussianHMM(k).set_params(np.eye(k)[0], p, means, covars)
    g = 5 * (np.arange(k) - (k - 1)) ** 2 / k ** 2
    return hmm, solve(p, np.zeros(k), g, horizon=400)


@pytest.mark.parametrize('by_precision', [False, True])
def test_a_wide_state_behind_the_arm_stalls_the_expected_pose_not_the_precision_weighted(
        by_precision):
    """Without any timed push: the expected pose five ticks ahead stands behind the arm
    (the hub's mean outweighs the sharp state ahead) and the arm never leaves; weighed by
    each state's precision the command goes to the sharp state ahead, the belief follows
    the arm there and on along the chain to its end."""
    hmm, policy = _hub_chain()
    ex = LatentExecutor(hmm, policy, lookahead=5, precision_weighted=by_precision)
    commands = servo_loop(ex, hmm.means_[0], 300)
    assert ex.pushes_ == 0
    if by_precision:
        assert commands[-1] > 0.9 and np.all(np.isfinite(commands))
    else:       # it stands (a two-tick cycle between -0.021 and -0.002 rad), never ahead
        assert np.abs(commands).max() < 0.03


def test_the_precision_weighted_command_is_the_expected_pose_when_spreads_are_equal():
    """With one spread for every state the precision weights are the predicted masses: the
    two rules command the same pose (so the rule changes only what the spreads change)."""
    hmm, policy = _line_chain()
    runs = [servo_loop(LatentExecutor(hmm, policy, lookahead=3, precision_weighted=w),
                       hmm.means_[0], 40) for w in (False, True)]
    np.testing.assert_allclose(runs[1], runs[0], rtol=0, atol=1e-12)
