"""Initial parameters for :class:`SparseGaussianHMM` with a sparse, sensible structure.

k-means on the standardised observations gives the states. Transitions come from temporal
succession: the label pairs of consecutive samples in each sequence, counted. Self-loops are
added, and links to each state's ``neighbours`` nearest states, with small pseudo-counts, so
EM can move mass between states the demonstrations passed close to. EM keeps every zero at
zero, so this structure is the free dynamics' support.

``context`` (N, C) adds features used only to form the states, not as emissions: the GLI of
each sample, for instance. The hooked band and the band wound once happen in the same poses;
clustered on joints alone, one state would hold both, and a transition out of it would jump
a winding without winding, which is exactly what the paper's free dynamics must not allow
(only compatible, demonstrated transitions). With the GLI as context, states do not mix
winding levels, and neighbour links whose context differs by more than
``max_context_step`` are left out.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import scipy.sparse as sp
from scipy.cluster.vq import vq
from scipy.spatial import cKDTree

from .hmm import SparseGaussianHMM, split


def nearest(data: np.ndarray, code_book: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Index of the nearest code (Euclidean) of each row of data (N, D), (N,) int32.
    scipy's ``vq`` row by row, in chunks: it holds an (N, K) array otherwise (1.6 GB at
    1 kHz and K = 2000)."""
    labels = np.empty(len(data), dtype=np.int32)
    for s in range(0, len(data), chunk):
        labels[s:s + chunk] = vq(data[s:s + chunk], code_book, check_finite=False)[0]
    return labels


def kmeans(data: np.ndarray, k: int, iterations: int, rng: np.random.Generator
           ) -> tuple[np.ndarray, np.ndarray]:
    """Lloyd's k-means from k distinct rows drawn by ``rng``: codes (k, D) and the labels
    (N,) of the last assignment, as scipy's ``kmeans2(minit='points', missing='warn')``
    computes them (same draws, same assignment, same sums; test_hmm checks the two agree),
    in O(N + k) memory. A code that loses all its rows keeps its place (the caller drops
    the states no row is labelled with)."""
    code_book = data[rng.choice(len(data), size=int(k), replace=False)]
    labels = np.zeros(len(data), dtype=np.int32)
    for _ in range(iterations):
        labels = nearest(data, code_book)
        counts = np.bincount(labels, minlength=len(code_book))
        sums = np.zeros_like(code_book)
        np.add.at(sums, labels, data)
        members = counts > 0
        code_book = code_book.copy()
        code_book[members] = sums[members] / counts[members, None]
    return code_book, labels


def init_from_sequences(X: np.ndarray, lengths: Sequence[int], n_states: int, seed: int = 0,
                        covariance_type: str = 'diag', neighbours: int = 4,
                        self_count: float = 1.0, neighbour_count: float = 0.1,
                        kmeans_iter: int = 10, covars_prior: float = 1e-6,
                        pooled_weight: float = 2.0, min_covar: float = 1e-6,
                        kmeans_init: str = 'points', context: np.ndarray | None = None,
                        context_weight: float = 5.0, max_context_step: float = 0.1,
                        variance_floor=0.0) -> SparseGaussianHMM:
    """A SparseGaussianHMM with parameters initialised from the data.

    Parameters
    ----------
    X : (N, D) observations; lengths : lengths of the sequences in X.
    n_states : states asked for; clusters k-means leaves empty are dropped.
    seed : seed of k-means.
    neighbours, neighbour_count : links to the nearest states and their pseudo-count.
    self_count : pseudo-count of each self-loop.
    pooled_weight : weight (in samples) of the pooled within-cluster variance in each state's
        initial variance, so states with few samples get sensible covariances.
    min_covar : added to every initial variance (a dimension that never moves, such as a
        joint held still in every demonstration, has none of its own).
    context, context_weight, max_context_step : see the module docstring; the context is
        standardised and weighted by ``context_weight`` for the clustering.
    variance_floor : scalar or (D,), the model's ``min_covar``: no variance below it, at
        initialisation or after any EM step.
    """
    X = np.asarray(X, dtype=float)
    seqs = split(X, lengths)
    if n_states > len(X):
        raise ValueError(f'{n_states} states need at least as many samples, got {len(X)}')
    scale = X.std(axis=0)
    scale[scale == 0] = 1.0
    Z = (X - X.mean(axis=0)) / scale
    if context is not None:
        context = np.asarray(context, dtype=float).reshape(len(X), -1)
        c_scale = context.std(axis=0)
        c_scale[c_scale == 0] = 1.0
        Z = np.hstack([Z, context_weight * (context - context.mean(axis=0)) / c_scale])
    if kmeans_init != 'points':
        raise ValueError(f"kmeans_init must be 'points', got {kmeans_init!r}")
    centers, labels = kmeans(Z, n_states, kmeans_iter, np.random.default_rng(seed))
    used = np.unique(labels)
    remap = -np.ones(n_states, dtype=int)
    remap[used] = np.arange(len(used))
    labels, centers = remap[labels], centers[used]
    k, d = len(used), X.shape[1]

    start = np.zeros(k)
    pairs_from, pairs_to = [], []
    offset = 0
    for x in seqs:
        lab = labels[offset:offset + len(x)]
        offset += len(x)
        start[lab[0]] += 1
        pairs_from.append(lab[:-1])
        pairs_to.append(lab[1:])
    pairs_from, pairs_to = np.concatenate(pairs_from), np.concatenate(pairs_to)
    counts = sp.csr_matrix((np.ones(len(pairs_from)), (pairs_from, pairs_to)), shape=(k, k))
    tree = cKDTree(centers)
    _, near = tree.query(centers, k=min(neighbours + 1, k))
    near = np.atleast_2d(near)
    src = np.repeat(np.arange(k), near.shape[1])
    dst = near.ravel()
    if context is not None:
        mean_context = np.zeros((k, context.shape[1]))
        np.add.at(mean_context, labels, context)
        mean_context /= np.bincount(labels, minlength=k)[:, None]
        close = np.all(np.abs(mean_context[src] - mean_context[dst]) <= max_context_step,
                       axis=1)
        src, dst = src[close], dst[close]
    extra = sp.csr_matrix((np.full(len(src), neighbour_count), (src, dst)), shape=(k, k))
    counts = counts + extra + sp.identity(k) * self_count
    row_sums = np.asarray(counts.sum(axis=1)).ravel()
    transmat = sp.diags(1.0 / row_sums) @ counts

    means = np.zeros((k, d))
    np.add.at(means, labels, X)
    n = np.bincount(labels, minlength=k).astype(float)
    means /= n[:, None]
    diff = X - means[labels]
    if covariance_type == 'diag':
        scatter = np.zeros((k, d))
        np.add.at(scatter, labels, diff * diff)
        pooled = scatter.sum(axis=0) / len(X)
        covars = (scatter + pooled_weight * pooled) / (n + pooled_weight)[:, None] + min_covar
    else:
        scatter = np.zeros((k, d, d))
        np.add.at(scatter, labels, np.einsum('ni,nj->nij', diff, diff))
        pooled = scatter.sum(axis=0) / len(X)
        covars = ((scatter + pooled_weight * pooled) / (n + pooled_weight)[:, None, None]
                  + min_covar * np.eye(d))
    model = SparseGaussianHMM(k, covariance_type, covars_prior=covars_prior,
                              min_covar=variance_floor)
    return model.set_params(start / start.sum(), transmat, means, model.floor_covars(covars))
