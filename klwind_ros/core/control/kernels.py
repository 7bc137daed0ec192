"""Compiled loops of latent KL control over the CSR arrays of the free dynamics (numba).

The backward pass (:func:`backward`, over desirabilities with an extended exponent) and the
control tick's lookahead (:func:`lookahead`) written out over the non-zeros, with the
guarantees of :mod:`klwind_ros.core.control.klcontrol`: no NaN, +inf cost-to-go for a state
none of whose successors has a finite one, and the free dynamics for such a state's row of
the policy.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

LN2 = math.log(2.0)
_NO_EXPONENT = -(1 << 62)
#: the exponent of z = 0: its terms fall below every real one (v = 2^61 ln 2 = 1.6e18 nats;
#: the main job's v spans 3e5), so the row loop needs no zero test (8% of the pass)
_ZERO_EXPONENT = -(1 << 61)
_SMALLEST_NORMAL = 2.0 ** -1022
_MANT_BITS = np.int64((1 << 52) - 1)    # a float64's fraction bits ...
_HALF_BITS = np.int64(1022 << 52)       # ... and the exponent bits of [0.5, 1)
#: 2^-d for the alignment of two binary exponents d apart (beyond 1074: zero)
_POW2 = np.ldexp(1.0, -np.arange(1076))


def backward(indptr, indices, data, log_p, running_cost, terminal_cost, horizon, settle, value):
    """Cost-to-go into ``value`` (T + 1, K): v_T = g, v_t = c_t - log sum P exp(-v_t+1),
    with c_t = q, plus g in the last ``settle`` steps.

    The recursion is linear in the desirabilities z = exp(-v): z_t = exp(-c_t) P z_t+1. They
    span far more than a float's range (v spans 300,000 nats on the main job's model, and
    half of all rows have every successor more than 745 nats above the cheapest state), so
    each z is carried as a mantissa in [0.5, 1) and a binary exponent (:func:`_backward_z`):
    the loop is multiplications and additions of aligned terms, with no exp or log, and
    v = -(log m + e log 2) is taken at the end over the whole table (:func:`neg_log_extended`).
    ``log_p`` (the
    log of ``data``) is not needed here; it is the policy's. An unreachable state (all
    successors' z zero, or an infinite cost) gets z = 0, v = +inf; no NaN for finite or
    infinite costs. The log-domain kernel it replaced (one exp and one log per state and
    step, a log-sum-exp for the rows that underflowed) agrees to 1e-13 relative and took
    1.7 to 2.5 times as long (bench/kl_backward.py, docs/performance.md)."""
    k = len(running_cost)
    q = np.asarray(running_cost, dtype=float)
    g = np.asarray(terminal_cost, dtype=float)
    p_mant, p_exp = np.frexp(np.asarray(data, dtype=float))
    parts = []
    for c in (q, g, q + g):
        mant, exponent = np.empty(k), np.empty(k, np.int64)
        _exp_neg(c, mant, exponent)
        parts += [mant, exponent]
    _backward_z(indptr, indices, p_mant, p_exp.astype(np.int64), *parts, int(horizon),
                int(settle), value, np.empty((2, k), np.int64), _POW2)


SQRT_HALF = math.sqrt(0.5)


@njit(cache=True, nogil=True, error_model='numpy')
def neg_log_extended(mant, exponent):
    """-(log m + e log 2) in place of the mantissas ``mant`` (n,) in [0.5, 1) with binary
    exponents ``exponent`` (n,); +inf where m = 0.

    log m = 2 atanh(s), s = (m - 1) / (m + 1), with m first brought into [1/sqrt 2, sqrt 2)
    so that |s| < 0.172 and the series to s^21 is exact to rounding (a few ulp of numpy's
    log: test_klcontrol). Branch-free arithmetic that LLVM vectorises (``error_model``
    numpy drops the division's zero check), 2 to 3 times numpy's log here, which is scalar
    for float64 on this machine: 14 of the pass's 50 ms before."""
    for i in range(mant.size):
        m = mant[i]
        small = m < SQRT_HALF
        m2 = m * 2.0 if small else m
        e = exponent[i] - 1 if small else exponent[i]
        s = (m2 - 1.0) / (m2 + 1.0)
        s2 = s * s
        p = 1.0 / 21.0
        p = p * s2 + 1.0 / 19.0
        p = p * s2 + 1.0 / 17.0
        p = p * s2 + 1.0 / 15.0
        p = p * s2 + 1.0 / 13.0
        p = p * s2 + 1.0 / 11.0
        p = p * s2 + 1.0 / 9.0
        p = p * s2 + 1.0 / 7.0
        p = p * s2 + 1.0 / 5.0
        p = p * s2 + 1.0 / 3.0
        p = p * s2 + 1.0
        v = -(2.0 * s * p + e * LN2)
        mant[i] = v if m > 0.0 else math.inf


@njit(cache=True, nogil=True)
def _exp_neg(c, mant, exponent):
    """exp(-c) as mant 2^exponent, mant in [0.5, 1), for any c (0 for c = +inf, and for
    c > 1e18, whose exponent would not fit)."""
    for i in range(len(c)):
        x = c[i]
        if x > 1e18:             # exp(-x) is 2^-(1.4e18): nothing is that far, call it 0
            mant[i] = 0.0
            exponent[i] = 0
            continue
        k = math.floor(x / LN2)
        m, e = math.frexp(math.exp(-(x - k * LN2)))      # the argument in [0, ln 2]
        mant[i] = m
        exponent[i] = e - np.int64(k)


@njit(cache=True, nogil=True)
def _backward_z(indptr, indices, p_mant, p_exp, q_mant, q_exp, g_mant, g_exp, s_mant, s_exp,
                horizon, settle, value, exponent, pow2):
    """z_t = exp(-c_t) P z_t+1 with every z as mant 2^exponent, the mantissas in ``value``
    (T + 1, K; 0: z = 0), the exponents of two steps in ``exponent`` (2, K); each row's
    terms aligned to its largest exponent as they come (one pass). A step's row of
    ``value`` becomes v = -log z (:func:`neg_log_extended`) once the step before it is done."""
    k = len(q_mant)
    buf = np.empty(1)            # x's bits through a view: numba has no scalar bit cast
    bits = buf.view(np.int64)
    for i in range(k):
        value[horizon, i] = g_mant[i]
        exponent[horizon % 2, i] = g_exp[i] if g_mant[i] > 0.0 else _ZERO_EXPONENT
    for t in range(horizon - 1, -1, -1):
        m_next, e_next, m_now, e_now = value[t + 1], exponent[(t + 1) % 2], value[t], \
            exponent[t % 2]
        if t >= horizon - settle:
            c_mant, c_exp = s_mant, s_exp
        else:
            c_mant, c_exp = q_mant, q_exp
        for i in range(k):
            top = _NO_EXPONENT
            s = 0.0
            for p in range(indptr[i], indptr[i + 1]):
                j = indices[p]
                e = e_next[j] + p_exp[p]
                if e > top:                      # a larger term: rescale the sum so far
                    d = e - top
                    s = s * pow2[d] if d < 1075 else 0.0
                    top = e
                    s += p_mant[p] * m_next[j]
                else:
                    d = top - e
                    if d < 1075:
                        s += p_mant[p] * m_next[j] * pow2[d]
            x = s * c_mant[i]
            if top == _NO_EXPONENT or not x > 0.0:
                m_now[i] = 0.0
                e_now[i] = _ZERO_EXPONENT
                continue
            if x >= _SMALLEST_NORMAL:
                # frexp from the bits (14% of the pass as a call, 2026-12-17; git show
                # c876647:docs/performance.md): x
                # is normal here (the row's largest term is a product of mantissas >= 0.25)
                buf[0] = x
                b = bits[0]
                bits[0] = (b & _MANT_BITS) | _HALF_BITS
                m_now[i] = buf[0]
                e_now[i] = top + c_exp[i] + (b >> 52) - 1022
            else:              # x subnormal: only where P stores an explicit zero on top
                m, e = math.frexp(x)
                m_now[i] = m
                e_now[i] = top + c_exp[i] + e
        neg_log_extended(m_next, e_next)          # row t + 1 is not needed any more
    neg_log_extended(value[0], exponent[0])


@njit(cache=True, nogil=True)
def policy_row(indptr, indices, data, log_p, v_next, i, out):
    """Row i of the policy u_t (transition probabilities in ``out`` at row i's CSR
    positions), from v_t+1: P exp(-v_t+1) normalised over the row; the free dynamics where
    no successor has a finite cost-to-go."""
    m = -math.inf
    for p in range(indptr[i], indptr[i + 1]):
        x = log_p[p] - v_next[indices[p]]
        if x > m:
            m = x
    if not m > -math.inf:
        for p in range(indptr[i], indptr[i + 1]):
            out[p] = data[p]
        return
    s = 0.0
    for p in range(indptr[i], indptr[i + 1]):
        e = math.exp(log_p[p] - v_next[indices[p]] - m)
        out[p] = e
        s += e
    for p in range(indptr[i], indptr[i + 1]):
        out[p] /= s


@njit(cache=True, nogil=True)
def expected_terminal(indptr, indices, data, log_p, running_cost, terminal_cost, settle, value,
                      feature, out):
    """E[f(x_T) | x_t = k] under the policy into ``out`` (T + 1, K), for the per-state
    feature f (K,): out_T = f, out_t = u_t out_t+1. One pass and one exp per non-zero: the
    policy's row i is P[i, j] exp(-v_t+1(j)) / exp(c_t(i) - v_t(i)) (klcontrol), with c_t the
    backward pass's cost (q, plus g in the last ``settle`` steps), normalised once more over
    the row against rounding; the free dynamics in a row where v_t is +inf."""
    horizon = value.shape[0] - 1
    k = len(feature)
    for i in range(k):
        out[horizon, i] = feature[i]
    for t in range(horizon - 1, -1, -1):
        v_next, v_now, f_next, f_now = value[t + 1], value[t], out[t + 1], out[t]
        for i in range(k):
            c = running_cost[i] + (terminal_cost[i] if t >= horizon - settle else 0.0)
            base = v_now[i] - c
            s = 0.0
            m = 0.0
            if base < math.inf:
                for p in range(indptr[i], indptr[i + 1]):
                    w = math.exp(log_p[p] - v_next[indices[p]] + base)
                    s += w
                    m += w * f_next[indices[p]]
            if s > 0.0:
                f_now[i] = m / s
                continue
            s = 0.0
            m = 0.0
            for p in range(indptr[i], indptr[i + 1]):
                s += data[p]
                m += data[p] * f_next[indices[p]]
            f_now[i] = m / s if s > 0.0 else f_next[i]


@njit(cache=True, nogil=True)
def lookahead(indptr, indices, data, log_p, v_next, belief, steps, prior_steps, prior, ahead):
    """Push the belief (K,) through the policy u_t (from v_t+1): after ``prior_steps`` pushes
    into ``prior`` (the next tick's filter prediction, b u_t^prior_steps: one model step per
    control tick, or more when the planner ticks slower than the model), after ``steps``
    into ``ahead``. Only the rows of states with mass are built, and only once."""
    k = len(belief)
    u = np.empty(len(data))
    built = np.zeros(k, dtype=np.bool_)
    cur = np.zeros(k)
    nxt = np.zeros(k)
    support = np.empty(k, dtype=np.int64)
    new_support = np.empty(k, dtype=np.int64)
    seen = np.zeros(k, dtype=np.bool_)
    n_s = 0
    for i in range(k):
        if belief[i] != 0.0:
            cur[i] = belief[i]
            support[n_s] = i
            n_s += 1
    for step in range(max(steps, prior_steps)):
        n_new = 0
        for q in range(n_s):
            i = support[q]
            if not built[i]:
                policy_row(indptr, indices, data, log_p, v_next, i, u)
                built[i] = True
            b = cur[i]
            for p in range(indptr[i], indptr[i + 1]):
                j = indices[p]
                if not seen[j]:
                    seen[j] = True
                    new_support[n_new] = j
                    n_new += 1
                nxt[j] += b * u[p]
        for q in range(n_s):
            cur[support[q]] = 0.0
        for q in range(n_new):
            j = new_support[q]
            cur[j] = nxt[j]
            nxt[j] = 0.0
            seen[j] = False
            support[q] = j
        n_s = n_new
        if step == prior_steps - 1:
            for j in range(k):
                prior[j] = cur[j]
            # the prediction is whole; further pushes only make the command, where mass
            # below 1e-18 of the largest moves the expected pose by less than 1e-17 rad
            # (a wide filter leaves a tail over every state: each push was over all rows)
            top = 0.0
            for q in range(n_s):
                if cur[support[q]] > top:
                    top = cur[support[q]]
            kept = 0
            for q in range(n_s):
                j = support[q]
                if cur[j] > top * 1e-18:
                    support[kept] = j
                    kept += 1
                else:
                    cur[j] = 0.0
            n_s = kept
        if step == steps - 1:
            for j in range(k):
                ahead[j] = cur[j]


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels on a tiny problem."""
    indptr = np.array([0, 1], dtype=np.int32)
    indices = np.array([0], dtype=np.int32)
    data, log_p, cost = np.ones(1), np.zeros(1), np.zeros(1)
    value = np.empty((2, 1))
    backward(indptr, indices, data, log_p, cost, cost, 1, 0, value)
    lookahead(indptr, indices, data, log_p, value[1], np.ones(1), 1, 1, np.empty(1),
              np.empty(1))
    expected_terminal(indptr, indices, data, log_p, cost, cost, 0, value, cost,
                      np.empty((2, 1)))
    one = np.ones((1, 1))
    filter_step(one, one, cost, np.zeros(1), np.ones(1), True, cost, 0.0, 1.0, False,
                np.empty(1))


@njit(cache=True, nogil=True)
def filter_step(mu, prec, const, y, prior, has_prior, state_gli, gli, gli_sigma, use_gli,
                belief):
    """One step of the belief filter with diagonal Gaussians, into ``belief`` (K,): the log
    likelihood const - (y - mu)^2 prec / 2 of each state (mu, prec (K, D), y (D,)), less
    ((gli - state_gli) / gli_sigma)^2 / 2 with ``use_gli``, plus log ``prior`` (K,) when
    ``has_prior``, normalised. If the prior leaves no state that explains y (every log
    posterior -inf), the likelihood alone (a restart), as the numpy step does."""
    k = mu.shape[0]
    top = -math.inf
    top_ll = -math.inf
    for i in range(k):
        ll = _state_log_likelihood(mu, prec, const, y, i, state_gli, gli, gli_sigma, use_gli)
        if ll > top_ll:
            top_ll = ll
        la = ll
        if has_prior:
            la = ll + math.log(prior[i]) if prior[i] > 0.0 else -math.inf
        belief[i] = la
        if la > top:
            top = la
    if not top > -math.inf:                  # the controlled chain cannot explain y
        for i in range(k):
            belief[i] = _state_log_likelihood(mu, prec, const, y, i, state_gli, gli,
                                              gli_sigma, use_gli)
        top = top_ll
    total = 0.0
    for i in range(k):
        b = math.exp(belief[i] - top)
        belief[i] = b
        total += b
    for i in range(k):
        belief[i] /= total


@njit(cache=True, nogil=True, inline='always')
def _state_log_likelihood(mu, prec, const, y, i, state_gli, gli, gli_sigma, use_gli):
    """State i's log likelihood of y (and of the measured GLI, with ``use_gli``)."""
    ll = 0.0
    for d in range(mu.shape[1]):
        r = y[d] - mu[i, d]
        ll += r * r * prec[i, d]
    ll = const[i] - 0.5 * ll
    if use_gli:
        r = (gli - state_gli[i]) / gli_sigma
        ll -= 0.5 * r * r
    return ll
