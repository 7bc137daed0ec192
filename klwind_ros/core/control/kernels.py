"""Compiled loops of latent KL control over the CSR arrays of the free dynamics (numba).

The backward pass (:func:`backward`) and the control tick's lookahead (:func:`lookahead`)
written out over the non-zeros, with the log-domain guarantees of
:mod:`klwind_ros.core.control.klcontrol`: no NaN, +inf cost-to-go for a state none of whose
successors has a finite one, and the free dynamics for such a state's row of the policy.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..learning.passes import EXP_ZERO, row_lse

#: A row sum of the shifted desirabilities below this is recomputed by a log-sum-exp.
TINY = 1e-280


@njit(cache=True, nogil=True)
def backward(indptr, indices, data, log_p, running_cost, terminal_cost, horizon, settle, value):
    """Cost-to-go into ``value`` (T + 1, K): v_T = g, v_t = c_t - log sum P exp(-v_t+1),
    with c_t = q, plus g in the last ``settle`` steps.

    Each step shifts the desirabilities exp(-v) by the smallest finite v, so one exp per
    state and one product over the non-zeros do the work; a row whose shifted sum falls
    below ``TINY`` (all its successors far costlier than the cheapest state) is recomputed
    exactly by a log-sum-exp over its non-zeros."""
    k = len(running_cost)
    z = np.empty(k)
    neg_v = np.empty(k)
    for i in range(k):
        value[horizon, i] = terminal_cost[i]
    for t in range(horizon - 1, -1, -1):
        low = math.inf
        for j in range(k):
            x = value[t + 1, j]
            if x < low:
                low = x
        if low == math.inf:              # nothing reachable at all
            for i in range(k):
                value[t, i] = math.inf
            continue
        for j in range(k):
            x = value[t + 1, j]
            neg_v[j] = -x
            z[j] = math.exp(low - x) if x - low < -EXP_ZERO else 0.0
        for i in range(k):
            s = 0.0
            for p in range(indptr[i], indptr[i + 1]):
                s += data[p] * z[indices[p]]
            if s > TINY:
                lse = math.log(s) - low
            else:
                lse = row_lse(indptr, indices, log_p, neg_v, i)
            cost = running_cost[i]
            if t >= horizon - settle:
                cost += terminal_cost[i]
            value[t, i] = cost - lse if lse > -math.inf else math.inf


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
