"""Gaussian HMM with a sparse transition matrix, trained by EM (Baum-Welch).

EM never turns a zero transition into a non-zero one, so a sparse initial structure stays
sparse, and every iteration costs O(N nnz + N K D) instead of hmmlearn's O(N K^2). The
transition matrix of the fitted model is the planner's free dynamics.

Numerics: the forward pass renormalises per step, (A^T alpha_{t-1}) exp(log b_t - max), in
the log domain where every share would underflow, so emissions that underflow relative to
each other (14-dim Gaussians, thousands of states) never zero the filter. The backward pass
uses the same per-step scale and goes to the log domain for a step where that would
overflow. Both are compiled loops over the CSR arrays (:mod:`.passes`). Shapes: X is (N, D)
with ``lengths`` summing to N; K states.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_factor, cho_solve

from . import passes

COVARIANCE_TYPES = ('diag', 'full')
#: Occupancies (expected samples) below this are treated as a state not visited at all.
NEGLIGIBLE = 1e-200
_LOG_2PI = np.log(2 * np.pi)


def split(X: np.ndarray, lengths: Sequence[int] | None) -> list[np.ndarray]:
    """The sequences of X (N, D) given their lengths (default: one sequence)."""
    if not np.all(np.isfinite(X)):
        raise ValueError('observations contain NaN or inf')
    if lengths is None:
        return [X]
    lengths = np.asarray(lengths, dtype=int)
    if np.any(lengths < 1) or lengths.sum() != len(X):
        raise ValueError(f'lengths must be positive and sum to {len(X)}, got {lengths.tolist()}')
    return np.split(X, np.cumsum(lengths)[:-1])


@dataclass
class Monitor:
    """Convergence of EM: log-likelihood and time per iteration."""

    tol: float
    n_iter: int
    history: list = field(default_factory=list)     # log-likelihood before each M-step
    seconds: list = field(default_factory=list)

    @property
    def converged(self) -> bool:
        return (len(self.history) == self.n_iter
                or (len(self.history) > 1 and self.history[-1] - self.history[-2] < self.tol))


class SparseGaussianHMM:
    """Gaussian-emission HMM whose transition matrix is a scipy.sparse CSR matrix.

    Parameters
    ----------
    n_states : number of latent states K (of the initial parameters; pruning may remove some).
    covariance_type : 'diag' or 'full'.
    n_iter, tol : EM stops after ``n_iter`` iterations or when the log-likelihood gains less
        than ``tol``.
    covars_prior : added to the scatter before dividing by the occupancy, as hmmlearn's
        ``covars_prior`` with ``covars_weight=1``: a floor that keeps rarely visited states
        from collapsing (same units as the data squared).
    min_covar : scalar or (D,), a floor on every state's variances (diagonal entries),
        applied after each M-step: the measurement and tracking noise the model should
        expect, however still the demonstrations were (0: none, as hmmlearn).

    Attributes (after ``set_params`` or ``fit``)
    ----------
    startprob_ : (K,)
    transmat_ : scipy.sparse.csr_matrix (K, K), rows sum to 1
    means_ : (K, D)
    covars_ : (K, D) for 'diag', (K, D, D) for 'full'
    monitor_ : Monitor
    """

    def __init__(self, n_states: int, covariance_type: str = 'diag', n_iter: int = 20,
                 tol: float = 1e-2, covars_prior: float = 1e-6, min_covar=0.0) -> None:
        self.n_states = n_states
        self.covariance_type = covariance_type
        self.n_iter = n_iter
        self.tol = tol
        self.covars_prior = covars_prior
        self.min_covar = min_covar

    # parameters ---------------------------------------------------------------------------
    def set_params(self, startprob, transmat, means, covars) -> 'SparseGaussianHMM':
        """Set all parameters (transmat dense or sparse) and check them."""
        self.startprob_ = np.asarray(startprob, dtype=float)
        self.transmat_ = sp.csr_matrix(transmat, dtype=float)
        self.transmat_.eliminate_zeros()
        self.transmat_.sort_indices()
        self.means_ = np.asarray(means, dtype=float)
        self.covars_ = np.asarray(covars, dtype=float)
        self._check()
        return self

    def _check(self) -> None:
        if self.covariance_type not in COVARIANCE_TYPES:
            raise ValueError(f'covariance_type must be one of {COVARIANCE_TYPES}, '
                             f'got {self.covariance_type!r}')
        k, d = self.means_.shape
        if self.startprob_.shape != (k,) or self.transmat_.shape != (k, k):
            raise ValueError(f'startprob {self.startprob_.shape} and transmat '
                             f'{self.transmat_.shape} do not fit {k} states')
        if not np.isclose(self.startprob_.sum(), 1.0) or np.any(self.startprob_ < 0):
            raise ValueError(f'startprob must be a distribution, sums to '
                             f'{self.startprob_.sum()}')
        rows = np.asarray(self.transmat_.sum(axis=1)).ravel()
        if not np.allclose(rows, 1.0) or np.any(self.transmat_.data < 0):
            bad = np.flatnonzero(~np.isclose(rows, 1.0))[:5]
            raise ValueError(f'transmat rows must sum to 1: rows {bad.tolist()} sum to '
                             f'{rows[bad].tolist()}')
        want = (k, d) if self.covariance_type == 'diag' else (k, d, d)
        if self.covars_.shape != want:
            raise ValueError(f'covars must have shape {want}, got {self.covars_.shape}')
        if self.covariance_type == 'diag' and np.any(self.covars_ <= 0):
            raise ValueError('diagonal covariances must be > 0')
        if not all(np.all(np.isfinite(a)) for a in (self.startprob_, self.transmat_.data,
                                                    self.means_, self.covars_)):
            raise ValueError('parameters contain NaN or inf')

    @property
    def n_features(self) -> int:
        return self.means_.shape[1]

    # emissions ----------------------------------------------------------------------------
    def log_emission(self, X: np.ndarray, dims=None, out: np.ndarray | None = None
                     ) -> np.ndarray:
        """log N(x_t | mu_k, Sigma_k), shape (N, K) (into ``out`` if given, diagonal
        covariances). With ``dims`` (indices), the marginal density of those features of X
        (N, len(dims)) instead."""
        X = np.asarray(X, dtype=float)
        means, covars = self.means_, self.covars_
        if dims is not None:
            dims = np.asarray(dims, dtype=int)
            means = means[:, dims]
            covars = (covars[:, dims] if self.covariance_type == 'diag'
                      else covars[:, dims[:, None], dims[None, :]])
        d = means.shape[1]
        if self.covariance_type == 'diag':
            # one matrix product, [x^2, x, 1] (N, 2D + 1) by the states' weights, so there is
            # no (N, K) temporary beside the result (1.6 GB at 1 kHz for all demonstrations)
            prec = 1.0 / covars
            const = -0.5 * (d * _LOG_2PI + np.sum(np.log(covars), axis=1)
                            + np.sum(means ** 2 * prec, axis=1))
            weights = np.vstack([-0.5 * prec.T, (means * prec).T, const[None, :]])
            design = np.hstack([X * X, X, np.ones((len(X), 1))])
            return np.matmul(design, weights, out=out)
        out = np.empty((len(X), len(means)))
        for k, (mu, cov) in enumerate(zip(means, covars)):
            factor = cho_factor(cov, lower=True)
            diff = X - mu
            quad = np.einsum('ij,ij->i', diff, cho_solve(factor, diff.T).T)
            logdet = 2.0 * np.sum(np.log(np.diag(factor[0])))
            out[:, k] = -0.5 * (d * _LOG_2PI + logdet + quad)
        return out

    # inference ----------------------------------------------------------------------------
    def _arrays(self):
        """The CSR arrays the compiled passes take (A, log A, A^T), cached for the matrix
        object (set_params and every M-step make a new one; the cache holds it, so its
        identity cannot be reused)."""
        a = self.transmat_
        if getattr(self, '_arrays_of', None) is not a:
            with np.errstate(divide='ignore'):
                log_data = np.log(a.data)
            at = a.T.tocsr()
            at.sort_indices()
            self._arrays_cache = (a.indptr, a.indices, a.data, log_data, at.indptr,
                                  at.indices, at.data)
            self._arrays_of = a
        return self._arrays_cache

    def _forward(self, logb: np.ndarray, out: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Filtered posteriors alpha (N, K) (rows sum to 1; into ``out`` if given) and log
        scale per step (N,)."""
        logb = np.ascontiguousarray(logb, dtype=float)
        n, k = logb.shape
        alpha = np.empty((n, k)) if out is None else out
        log_scale = np.empty(n)
        indptr, indices, data, *_ = self._arrays()
        bad = passes.forward(indptr, indices, data, self.startprob_, logb, alpha, log_scale)
        if bad >= 0:
            raise FloatingPointError(f'sample {bad} is impossible under the model')
        return alpha, log_scale

    def _smooth(self, logb: np.ndarray, alpha: np.ndarray, log_scale: np.ndarray,
                transitions: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """Smoothed posteriors gamma (N, K), written over ``alpha``, and with ``transitions``
        the expected number of each transition, sum_t xi_t(i, j), in the CSR order of the
        transition matrix (the log-domain guarantees: :mod:`.passes`)."""
        arrays = self._arrays()
        trans = np.zeros(len(arrays[2]))
        bad = passes.backward(*arrays, np.ascontiguousarray(logb, dtype=float), log_scale,
                              alpha, trans, bool(transitions))
        # (the passes make no NaN from finite input; the emissions are checked finite)
        if bad >= 0 or not np.all(np.isfinite(trans)):
            raise FloatingPointError(f'the backward pass failed at sample {max(bad, 0)}')
        return alpha, (trans if transitions else None)

    def score_sequence(self, X: np.ndarray) -> float:
        """Log-likelihood of one sequence."""
        return float(self._forward(self.log_emission(X))[1].sum())

    def score(self, X: np.ndarray, lengths: Sequence[int] | None = None) -> float:
        """Total log-likelihood of all sequences."""
        return sum(self.score_sequence(x) for x in split(X, lengths))

    def filter(self, X: np.ndarray) -> np.ndarray:
        """Forward filtering of one sequence: P(z_t | x_1..t), shape (N, K)."""
        return self._forward(self.log_emission(X))[0]

    def posteriors(self, X: np.ndarray, lengths: Sequence[int] | None = None) -> np.ndarray:
        """Smoothed posteriors P(z_t | all of its sequence), shape (N, K)."""
        out = []
        for x in split(X, lengths):
            logb = self.log_emission(x)
            alpha, log_scale = self._forward(logb)
            out.append(self._smooth(logb, alpha, log_scale)[0])
        return np.vstack(out)

    def viterbi(self, X: np.ndarray) -> tuple[float, np.ndarray]:
        """Most likely state path of one sequence: (log-probability, states (N,))."""
        logb = self.log_emission(X)
        n, k = logb.shape
        csc = self.transmat_.tocsc()
        csc.sort_indices()
        cols = np.repeat(np.arange(k), np.diff(csc.indptr))   # transitions grouped by target
        rows, log_a = csc.indices, np.log(csc.data)
        targets = np.flatnonzero(np.diff(csc.indptr))          # states with a predecessor
        starts = csc.indptr[targets]
        index = np.arange(len(rows))
        back = np.zeros((n, k), dtype=np.int64)
        with np.errstate(divide='ignore'):
            delta = np.log(self.startprob_) + logb[0]
            for t in range(1, n):
                cand = delta[rows] + log_a
                best = np.full(k, -np.inf)
                best[targets] = np.maximum.reduceat(cand, starts)
                first = np.minimum.reduceat(np.where(cand == best[cols], index, len(rows)),
                                            starts)
                back[t, targets] = rows[first]
                delta = best + logb[t]
        path = np.empty(n, dtype=np.int64)
        path[-1] = int(np.argmax(delta))
        for t in range(n - 1, 0, -1):
            path[t - 1] = back[t, path[t]]
        return float(delta.max()), path

    # learning -----------------------------------------------------------------------------
    def _estep(self, X: np.ndarray, lengths) -> tuple[float, dict]:
        k, d = self.means_.shape
        # the expected transitions follow the CSR order (tocoo of a sorted csr keeps it)
        stats = {'start': np.zeros(k), 'trans': np.zeros(self.transmat_.nnz),
                 'post': np.zeros(k), 'obs': np.zeros((k, d)),
                 'obs2': np.zeros((k, d)) if self.covariance_type == 'diag'
                 else np.zeros((k, d, d))}
        seqs = split(X, lengths)
        # two (longest sequence, K) buffers for all sequences and, within fit, all
        # iterations: freshly allocated, each would page-fault its way in (at 1 kHz that
        # cost more than the passes themselves)
        n_max = max(len(x) for x in seqs)
        work = getattr(self, '_work', None)
        if work is None or work[0].shape[0] < n_max or work[0].shape[1] != k:
            work = (np.empty((n_max, k)), np.empty((n_max, k)))
        if getattr(self, '_keep_work', False):
            self._work = work
        total = 0.0
        for x in seqs:
            n = len(x)
            if self.covariance_type == 'diag':
                logb = self.log_emission(x, out=work[0][:n])
            else:
                logb = self.log_emission(x)
            alpha, log_scale = self._forward(logb, out=work[1][:n])
            gamma, trans = self._smooth(logb, alpha, log_scale, transitions=True)
            total += log_scale.sum()
            stats['start'] += gamma[0]
            x = np.ascontiguousarray(x, dtype=float)
            if self.covariance_type == 'diag':
                passes.moments(gamma, x, stats['post'], stats['obs'], stats['obs2'])
            else:
                passes.moments_full(gamma, x, stats['post'], stats['obs'], stats['obs2'])
            stats['trans'] += trans
        return total, stats

    def _mstep(self, stats: dict) -> None:
        start = stats['start']
        self.startprob_ = start / start.sum()
        coo = self.transmat_.tocoo()
        counts = sp.csr_matrix((stats['trans'], (coo.row, coo.col)), shape=self.transmat_.shape)
        row_sums = np.asarray(counts.sum(axis=1)).ravel()
        # a state (all but) never visited keeps its old row: nothing to learn from, and a
        # denormal row sum would overflow its reciprocal
        keep = row_sums < NEGLIGIBLE
        counts = sp.diags(np.where(keep, 0.0, 1.0 / np.where(keep, 1.0, row_sums))) @ counts
        if np.any(keep):
            counts = counts + sp.diags(keep.astype(float)) @ self.transmat_
        self.transmat_ = sp.csr_matrix(counts)
        self.transmat_.sort_indices()
        post = stats['post']
        denom = np.maximum(post, NEGLIGIBLE)[:, None]
        visited = post >= NEGLIGIBLE
        means = np.where(visited[:, None], stats['obs'] / denom, self.means_)
        if self.covariance_type == 'diag':
            scatter = stats['obs2'] - 2 * means * stats['obs'] + means ** 2 * post[:, None]
            covars = (self.covars_prior + scatter) / np.maximum(post, 1e-5)[:, None]
            covars = np.where(visited[:, None], covars, self.covars_)
        else:
            outer = np.einsum('ki,kj->kij', stats['obs'], means)
            scatter = (stats['obs2'] - outer - outer.transpose(0, 2, 1)
                       + np.einsum('ki,kj->kij', means, means) * post[:, None, None])
            covars = ((self.covars_prior * np.eye(self.n_features) + scatter)
                      / np.maximum(post, 1e-5)[:, None, None])
            covars = np.where(visited[:, None, None], covars, self.covars_)
        self.means_, self.covars_ = means, self.floor_covars(covars)

    def floor_covars(self, covars: np.ndarray) -> np.ndarray:
        """Variances raised to at least ``min_covar``."""
        floor = np.broadcast_to(np.asarray(self.min_covar, dtype=float), (covars.shape[1],))
        if self.covariance_type == 'diag':
            return np.maximum(covars, floor)
        diag = np.einsum('kii->ki', covars)
        return covars + np.einsum('ki,ij->kij', np.maximum(floor - diag, 0.0),
                                  np.eye(len(floor)))

    def em_step(self, X: np.ndarray, lengths: Sequence[int] | None = None) -> float:
        """One EM iteration; returns the log-likelihood of the parameters before it."""
        logprob, stats = self._estep(np.asarray(X, dtype=float), lengths)
        self._mstep(stats)
        return logprob

    def fit(self, X: np.ndarray, lengths: Sequence[int] | None = None,
            progress: Callable[[int, float, float], None] | None = None) -> 'SparseGaussianHMM':
        """EM from the parameters set (see :func:`init_from_sequences`) until convergence.

        ``progress(iteration, log_likelihood, seconds)`` is called after every iteration.
        """
        self._check()
        self.monitor_ = Monitor(self.tol, self.n_iter)
        self._keep_work = True
        try:
            for it in range(1, self.n_iter + 1):
                t0 = time.perf_counter()
                logprob = self.em_step(X, lengths)
                self.monitor_.history.append(logprob)
                self.monitor_.seconds.append(time.perf_counter() - t0)
                if progress is not None:
                    progress(it, logprob, self.monitor_.seconds[-1])
                if self.monitor_.converged:
                    break
        finally:
            self._keep_work, self._work = False, None
        self._check()
        return self


def prune(model: SparseGaussianHMM, keep: np.ndarray) -> SparseGaussianHMM:
    """A copy of ``model`` with only the states where ``keep`` (K,) is true.

    Rows are renormalised over the states kept; a state left with no successor gets a
    self-loop, so the free dynamics stays a proper (absorbing there) Markov chain.
    """
    keep = np.asarray(keep, dtype=bool)
    if not keep.any():
        raise ValueError('pruning would remove every state')
    idx = np.flatnonzero(keep)
    sub = model.transmat_[idx][:, idx].tocsr()
    row_sums = np.asarray(sub.sum(axis=1)).ravel()
    dead = row_sums <= 0
    sub = sp.diags(np.where(dead, 0.0, 1.0 / np.where(dead, 1.0, row_sums))) @ sub
    sub = sub + sp.diags(dead.astype(float))
    start = model.startprob_[idx]
    if start.sum() <= 0:
        raise ValueError('pruning would remove every start state')
    out = SparseGaussianHMM(len(idx), model.covariance_type, model.n_iter, model.tol,
                            model.covars_prior, model.min_covar)
    return out.set_params(start / start.sum(), sub, model.means_[idx], model.covars_[idx])


def reachable(model: SparseGaussianHMM) -> np.ndarray:
    """States reachable from a start state along non-zero transitions, (K,) bool."""
    from scipy.sparse.csgraph import breadth_first_order
    seen = np.zeros(len(model.startprob_), dtype=bool)
    for s in np.flatnonzero(model.startprob_ > 0):
        if not seen[s]:
            seen[breadth_first_order(model.transmat_, s, directed=True,
                                     return_predecessors=False)] = True
    return seen
