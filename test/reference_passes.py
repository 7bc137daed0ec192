"""The sparse HMM's passes as they were before the compiled kernels (issue 13): one scipy
sparse product per sample, a scaled backward pass with a log-domain fallback. Kept here,
test-only, as the reference the kernels of klwind_ros.core.learning.passes must equal."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def _row_logsumexp(matrix: sp.csr_matrix, values: np.ndarray) -> np.ndarray:
    """log sum_j exp(values[j]) over the non-zeros of each row (values at the columns), with
    -inf for rows whose entries are all -inf or that have none."""
    k = matrix.shape[0]
    out = np.full(k, -np.inf)
    nonempty = np.flatnonzero(np.diff(matrix.indptr))
    if not len(nonempty):
        return out
    starts = matrix.indptr[nonempty]
    top = np.maximum.reduceat(values, starts)
    finite = np.isfinite(top)
    row_of = np.repeat(np.arange(k), np.diff(matrix.indptr))
    row_top = np.full(k, -np.inf)
    row_top[nonempty] = top
    shifted = np.exp(values - np.where(np.isfinite(row_top[row_of]), row_top[row_of], 0.0))
    shifted[~np.isfinite(row_top[row_of])] = 0.0
    sums = np.add.reduceat(shifted, starts)
    with np.errstate(divide='ignore'):
        out[nonempty] = np.where(finite, top + np.log(np.where(finite, sums, 1.0)), -np.inf)
    return out


def forward(hmm, logb):
    n, k = logb.shape
    alpha = np.empty((n, k))
    log_scale = np.empty(n)
    transpose = hmm.transmat_.T.tocsr()
    predicted = hmm.startprob_
    with np.errstate(divide='ignore'):
        for t in range(n):
            if t:
                predicted = transpose @ alpha[t - 1]
            la = np.log(predicted) + logb[t]
            top = la.max()
            if not np.isfinite(top):
                raise FloatingPointError(f'sample {t} is impossible under the model')
            a = np.exp(la - top)
            total = a.sum()
            alpha[t] = a / total
            log_scale[t] = top + np.log(total)
    return alpha, log_scale


def smooth_scaled(hmm, logb, alpha, log_scale):
    """Scaled recursion; None where it cannot be trusted."""
    with np.errstate(over='ignore', invalid='ignore', divide='ignore'):
        u = np.exp(np.minimum(logb - log_scale[:, None], 700.0))
        n, k = logb.shape
        beta = np.empty((n, k))
        beta[-1] = 1.0
        for t in range(n - 2, -1, -1):
            beta[t] = hmm.transmat_ @ (u[t + 1] * beta[t + 1])
        gamma = alpha * beta
        total = gamma.sum(axis=1, keepdims=True)
        w = u[1:] * beta[1:]
        norm = np.einsum('tk,tk->t', (hmm.transmat_.T @ alpha[:-1].T).T, w)
    if not (np.all(np.isfinite(beta)) and np.all(np.isfinite(total)) and np.all(total > 0)
            and np.all(np.isfinite(norm)) and np.all(norm > 0)):
        return None
    a = hmm.transmat_.tocoo()
    w = w / norm[:, None]
    trans = np.einsum('tn,tn->n', alpha[:-1][:, a.row], w[:, a.col])
    return gamma / total, trans * a.data


def smooth_log(hmm, logb, alpha):
    """The same in the log domain."""
    n, k = logb.shape
    a = hmm.transmat_
    rows = np.repeat(np.arange(k), np.diff(a.indptr))
    cols = a.indices
    with np.errstate(divide='ignore', invalid='ignore'):
        log_a = np.log(a.data)
        log_alpha = np.log(alpha)
        log_beta = np.zeros((n, k))
        for t in range(n - 2, -1, -1):
            log_beta[t] = _row_logsumexp(a, log_a + (logb[t + 1] + log_beta[t + 1])[cols])
        lg = log_alpha + log_beta
        gamma = np.exp(lg - np.max(lg, axis=1, keepdims=True))
        gamma /= gamma.sum(axis=1, keepdims=True)
        trans = np.zeros(len(cols))
        for t in range(n - 1):
            term = log_alpha[t][rows] + log_a + (logb[t + 1] + log_beta[t + 1])[cols]
            xi = np.exp(term - term.max())
            trans += xi / xi.sum()
    return gamma, trans
