"""Compiled forward and backward passes of the sparse HMM over its CSR arrays (numba).

One loop over the samples, the sparse products written out over the non-zeros: the same
arithmetic as one scipy product per sample, without a Python call per sample (which was the
whole cost: issue 13, docs/performance.md).

Numerics (the guarantees :mod:`klwind_ros.core.learning.hmm` documents):

* forward: ``(A^T alpha_t-1) exp(log b_t - max)``, renormalised per step, and in the log
  domain, ``log(A^T alpha_t-1) + log b_t - max``, for a step where every share underflows:
  emissions that underflow relative to each other never zero the filter;
* backward: beta scaled by the forward pass's per-step scales, which keeps it of order one
  wherever the posterior has mass; where it would overflow (a state the filter ruled out
  that explains the rest far better), the step is done in the log domain, with a
  log-sum-exp over each row's non-zeros (see :func:`backward`).

The functions take plain arrays (CSR ``indptr``, ``indices``, ``data``) and write into the
arrays they are given; they do not allocate per sample.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

#: A scaled step's normaliser outside [TINY, HUGE], or a scaled beta above HUGE, sends the
#: step to the log domain (far from the denormals, 1e-308, and from overflow, 1.8e308).
TINY = 1e-280
HUGE = 1e280
#: exp(x) is exactly 0 below this (the smallest denormal is exp(-745.13)).
EXP_ZERO = -745.2


@njit(cache=True, nogil=True)
def forward(indptr, indices, data, startprob, logb, alpha, log_scale):
    """Filtered posteriors into ``alpha`` (N, K) and per-step log scales into ``log_scale``
    (N,), given the CSR arrays of the transition matrix and log emissions ``logb`` (N, K).
    Returns -1, or the first sample that no state can explain.

    The prediction A^T alpha_t-1 is scattered from the states alpha_t-1 gives mass to (a
    few in a thousand once the filter has settled on 14-dim Gaussians: the rest underflow
    to exact zeros), so a step costs the successors of those states, not nnz."""
    n, k = logb.shape
    pred = np.zeros(k)
    la = np.empty(k)
    support = np.empty(k, dtype=np.int64)     # states with alpha_t-1 > 0
    n_support = 0
    reached = np.empty(k, dtype=np.int64)     # successors of those states
    seen = np.zeros(k, dtype=np.bool_)
    for t in range(n):
        n_reached = 0
        if t == 0:
            for j in range(k):
                if startprob[j] > 0.0:
                    pred[j] = startprob[j]
                    seen[j] = True
                    reached[n_reached] = j
                    n_reached += 1
        else:
            for q in range(n_support):
                i = support[q]
                a = alpha[t - 1, i]
                for p in range(indptr[i], indptr[i + 1]):
                    j = indices[p]
                    if not seen[j]:
                        seen[j] = True
                        reached[n_reached] = j
                        n_reached += 1
                    pred[j] += a * data[p]
        # alpha_j = pred_j exp(logb_j - top), top the best emission among the states reached
        top = -math.inf
        for q in range(n_reached):
            j = reached[q]
            if pred[j] > 0.0 and logb[t, j] > top:
                top = logb[t, j]
        if not top > -math.inf or top == math.inf or top != top:
            return t
        for j in range(k):
            alpha[t, j] = 0.0
        total = 0.0
        for q in range(n_reached):
            j = reached[q]
            e = pred[j] * math.exp(logb[t, j] - top) if pred[j] > 0.0 else 0.0
            alpha[t, j] = e
            total += e
        if not total > TINY:          # every state's share underflowed: the log domain
            top = -math.inf
            for q in range(n_reached):
                j = reached[q]
                la[j] = math.log(pred[j]) + logb[t, j] if pred[j] > 0.0 else -math.inf
                if la[j] > top:
                    top = la[j]
            total = 0.0
            for q in range(n_reached):
                j = reached[q]
                e = math.exp(la[j] - top)
                alpha[t, j] = e
                total += e
            if not total > 0.0 or total == math.inf:      # NaN in the emissions
                return t
        n_support = 0
        for q in range(n_reached):
            j = reached[q]
            pred[j] = 0.0
            seen[j] = False
            if alpha[t, j] > 0.0:
                alpha[t, j] /= total
                support[n_support] = j
                n_support += 1
        log_scale[t] = top + math.log(total)
    return -1


@njit(cache=True, nogil=True)
def row_lse(indptr, indices, log_data, v, i):
    """log sum_j a_ij exp(v_j) over row i's non-zeros, in the log domain (-inf if none).
    Shared with the KL backward pass (:mod:`klwind_ros.core.control.kernels`)."""
    m = -math.inf
    for p in range(indptr[i], indptr[i + 1]):
        x = log_data[p] + v[indices[p]]
        if x > m:
            m = x
    if not m > -math.inf or m == math.inf:
        return m
    s = 0.0
    for p in range(indptr[i], indptr[i + 1]):
        x = log_data[p] + v[indices[p]] - m
        if x > EXP_ZERO:
            s += math.exp(x)
    return m + math.log(s)


@njit(cache=True, nogil=True)
def backward(indptr, indices, data, log_data, t_indptr, t_indices, t_data, logb, log_scale,
             alpha, trans, with_transitions):
    """Smoothed posteriors, written over ``alpha`` (N, K) in place (alpha_t is not needed
    once gamma_t is known), and with ``with_transitions`` the expected transition counts
    sum_t xi_t added into ``trans`` (nnz,), in CSR order. ``t_*`` are the CSR arrays of the
    transposed matrix (row j: the predecessors of j). Returns -1, or the step at which no
    path remains.

    beta is scaled by the forward pass's scales (``log_scale``), so sum_i alpha_t(i)
    beta_t(i) = 1: a beta that underflows to 0 belongs to a state whose posterior is below
    1e-300 anyway, and the scaled recursion needs no logarithm. Most of b_t+1 beta_t+1 is
    exactly zero (a state hundreds of standard deviations from the sample: 96% of them on
    the shipped demonstrations at K = 2000), so the product A (b beta) is scattered from its
    non-zeros to their predecessors. beta overflows only where the filter has ruled out a
    state that explains the rest far better than the states it kept (the posteriors are
    still fine, their representation is not); such a step is done in the log domain, and
    the pass returns to the scaled form as soon as beta fits again."""
    n, k = logb.shape
    beta = np.ones(k)
    lbeta = np.zeros(k)
    in_log = False
    w = np.zeros(k)
    r = np.zeros(k)
    v = np.empty(k)
    lg = np.empty(k)
    w_list = np.empty(k, dtype=np.int64)
    r_list = np.empty(k, dtype=np.int64)
    r_seen = np.zeros(k, dtype=np.bool_)
    b_list = np.arange(k)          # where beta may be non-zero (all of it at the end)
    n_b = k
    for t in range(n - 2, -1, -1):
        if not in_log:
            fits = True
            n_w = 0
            for q in range(n_b):
                j = b_list[q]
                if beta[j] == 0.0:
                    continue
                x = logb[t + 1, j] - log_scale[t + 1]
                if x < EXP_ZERO:
                    continue
                if x > 650.0:
                    fits = False
                    break
                e = math.exp(x) * beta[j]
                if e > HUGE:
                    fits = False
                    break
                if e > 0.0:
                    w[j] = e
                    w_list[n_w] = j
                    n_w += 1
            n_r = 0
            z = 0.0
            if fits:
                for q in range(n_w):
                    j = w_list[q]
                    e = w[j]
                    for p in range(t_indptr[j], t_indptr[j + 1]):
                        i = t_indices[p]
                        if not r_seen[i]:
                            r_seen[i] = True
                            r_list[n_r] = i
                            n_r += 1
                        r[i] += t_data[p] * e
                for q in range(n_r):
                    i = r_list[q]
                    z += alpha[t, i] * r[i]
            scaled = fits and z > TINY and z < HUGE
            if scaled:
                if with_transitions:
                    for q in range(n_r):
                        i = r_list[q]
                        a = alpha[t, i] / z
                        if a > 0.0:
                            for p in range(indptr[i], indptr[i + 1]):
                                trans[p] += a * data[p] * w[indices[p]]
                for q in range(n_b):
                    beta[b_list[q]] = 0.0
                for q in range(n_r):
                    i = r_list[q]
                    beta[i] = r[i]
                    b_list[q] = i
                n_b = n_r
                for i in range(k):
                    if alpha[t, i] != 0.0:
                        alpha[t, i] = alpha[t, i] * beta[i] / z
            for q in range(n_w):
                w[w_list[q]] = 0.0
            for q in range(n_r):
                i = r_list[q]
                r[i] = 0.0
                r_seen[i] = False
            if scaled:
                continue
            for j in range(k):
                lbeta[j] = math.log(beta[j]) if beta[j] > 0.0 else -math.inf
            in_log = True
        # the step in the log domain
        for j in range(k):
            v[j] = logb[t + 1, j] - log_scale[t + 1] + lbeta[j]
        m = -math.inf
        top = -math.inf
        for i in range(k):
            lbeta[i] = row_lse(indptr, indices, log_data, v, i)
            if lbeta[i] > top:
                top = lbeta[i]
            x = math.log(alpha[t, i]) + lbeta[i] if alpha[t, i] > 0.0 else -math.inf
            lg[i] = x
            if x > m:
                m = x
        if not m > -math.inf or m == math.inf or m != m:
            return t
        s = 0.0
        for i in range(k):
            s += math.exp(lg[i] - m)
        log_z = m + math.log(s)
        if with_transitions:
            for i in range(k):
                if alpha[t, i] > 0.0:
                    la = math.log(alpha[t, i]) - log_z
                    for p in range(indptr[i], indptr[i + 1]):
                        trans[p] += math.exp(la + log_data[p] + v[indices[p]])
        for i in range(k):
            alpha[t, i] = math.exp(lg[i] - log_z)
        if top < 600.0:
            for i in range(k):
                beta[i] = math.exp(lbeta[i])
                b_list[i] = i
            n_b = k
            in_log = False
    return -1


@njit(cache=True, nogil=True)
def moments(gamma, x, post, obs, obs2):
    """Add the posteriors' occupancies (K,), first moments (K, D) and diagonal second
    moments (K, D) of the samples x (N, D) into post, obs and obs2, visiting only the
    non-zeros of gamma (N, K) (a few per sample)."""
    n, k = gamma.shape
    d = x.shape[1]
    for t in range(n):
        for i in range(k):
            g = gamma[t, i]
            if g != 0.0:
                post[i] += g
                for a in range(d):
                    obs[i, a] += g * x[t, a]
                    obs2[i, a] += g * x[t, a] * x[t, a]


@njit(cache=True, nogil=True)
def moments_full(gamma, x, post, obs, obs2):
    """:func:`moments` with full second moments, obs2 (K, D, D)."""
    n, k = gamma.shape
    d = x.shape[1]
    for t in range(n):
        for i in range(k):
            g = gamma[t, i]
            if g != 0.0:
                post[i] += g
                for a in range(d):
                    obs[i, a] += g * x[t, a]
                    for b in range(d):
                        obs2[i, a, b] += g * x[t, a] * x[t, b]


def warm_up() -> None:
    """Compile (or load from numba's cache) the passes on a tiny problem."""
    indptr = np.array([0, 1], dtype=np.int32)
    indices = np.array([0], dtype=np.int32)
    data = np.ones(1)
    logb = np.zeros((2, 1))
    alpha, scale = np.empty((2, 1)), np.empty(2)
    forward(indptr, indices, data, np.ones(1), logb, alpha, scale)
    backward(indptr, indices, data, np.zeros(1), indptr, indices, data, logb, scale, alpha,
             np.zeros(1), True)
    moments(alpha, logb, np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1)))
    moments_full(alpha, logb, np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1, 1)))
