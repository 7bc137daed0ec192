"""Finite-horizon KL control in the latent space of the HMM (paper Sec. II, design notes 7).

Free dynamics P (the HMM's sparse transition matrix), running cost q(k) and terminal cost g(k)
per latent state. In the log domain (z = exp(-v) underflows at K = 2000, T = 1000):

    v_T = g,    v_t(k) = q(k) - log sum_k' P[k, k'] exp(-v_{t+1}(k')),

and the optimal policy, which only takes transitions that P allows,

    u_t(k' | k) = P[k, k'] exp(-v_{t+1}(k')) / exp(q(k) - v_t(k)).

A state none of whose successors has a finite cost-to-go gets v = +inf (never NaN); its row of
the policy keeps the free dynamics, since no choice is better than another there.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from . import kernels


def quadratic_costs(state_hand_distance_m: np.ndarray, state_gli: np.ndarray, hand_ref_m: float,
                    gli_ref: float, weight_hand: float, weight_gli: float,
                    weight_gli_running: float = 0.0,
                    gli_tolerance: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The paper's Eq. (6)-(7) per latent state: q = w_H (H_ref - H)^2, g = w_w (w_ref - w)^2,
    from the states' expected hand distance (m) and GLI; ``weight_gli_running`` > 0 adds
    w_r (w_ref - w)^2 to q, so every tick spent short of the target costs and the policy
    no longer leaves the winding to the end of the horizon (docs/findings.md, "The late plunge").

    ``gli_tolerance`` d > 0 takes max((w_ref - w)^2 - d^2, 0) for (w_ref - w)^2: every state
    within d of w_ref is as good as the target. The controller sets d to how near w_ref the
    demonstrations' GLI comes at H_ref (:func:`.controller.gli_tolerance`; 0 where they hold
    w_ref there: the paper's costs), so a target between the physics levels, which no settled
    band at H_ref reaches, no longer makes states partway through a plunge at the plunge's own
    hand distance the cheapest ends: the band ends at a level and the hand at H_ref."""
    gli_error2 = (gli_ref - np.asarray(state_gli, dtype=float)) ** 2
    if gli_tolerance:
        gli_error2 = np.maximum(gli_error2 - float(gli_tolerance) ** 2, 0.0)
    q = weight_hand * (hand_ref_m - np.asarray(state_hand_distance_m)) ** 2
    if weight_gli_running:
        q = q + weight_gli_running * gli_error2
    return q, weight_gli * gli_error2


@dataclass
class KLPolicy:
    """The solved control problem: cost-to-go v (T + 1, K) and what the policy needs."""

    transmat: sp.csr_matrix        # free dynamics P (K, K)
    log_p: np.ndarray              # log of P's non-zeros, CSR order
    running_cost: np.ndarray       # q (K,)
    value: np.ndarray              # v (T + 1, K); v[T] = g
    terminal_cost: np.ndarray      # g (K,)
    settle: int                    # steps before T that also pay g (see solve)

    @property
    def horizon(self) -> int:
        return self.value.shape[0] - 1

    def transition(self, t: int) -> sp.csr_matrix:
        """u_t as a sparse matrix with P's sparsity (rows sum to 1), 0 <= t < T."""
        t = min(max(t, 0), self.horizon - 1)
        p = self.transmat
        data = np.empty(len(p.data))
        v_next = self.value[t + 1]
        for i in range(p.shape[0]):
            kernels.policy_row(p.indptr, p.indices, p.data, self.log_p, v_next, i, data)
        return sp.csr_matrix((data, p.indices, p.indptr), shape=p.shape)

    def expected_terminal(self, feature: np.ndarray) -> np.ndarray:
        """E[f(x_T) | x_t = k] under the policy, (T + 1, K), for a per-state feature f (K,):
        what the policy leads to from each state at each time (for the hand distance: where
        the hand ends, used by the hand-distance shift of :mod:`.hand_shift`). O(T nnz)."""
        f = np.asarray(feature, dtype=float)
        p = self.transmat
        if f.shape != (p.shape[0],) or not np.all(np.isfinite(f)):
            raise ValueError(f'feature must be ({p.shape[0]},) finite values, got {f.shape}')
        out = np.empty_like(self.value)
        kernels.expected_terminal(p.indptr, p.indices, p.data, self.log_p, self.running_cost,
                                  self.terminal_cost, int(self.settle), self.value, f, out)
        return out


def solve(transmat: sp.csr_matrix, running_cost: np.ndarray, terminal_cost: np.ndarray,
          horizon: int, settle: int = 0) -> KLPolicy:
    """Backward pass (compiled: :func:`.kernels.backward`, the desirabilities with an extended
    exponent, the values in the log domain); O(T nnz).

    ``settle`` > 0 adds the terminal cost to the running cost of the last ``settle`` steps,
    so the policy must reach the terminal target that many steps before the end and stay
    there. Without it, the policy is free to reach the target at the very last step, and it
    did: in closed loop it left the second winding to the last second of the horizon, where a
    small command latency was enough to miss it (docs/findings.md). The paper's problem is
    settle = 0."""
    p = sp.csr_matrix(transmat)
    p.sort_indices()
    q = np.asarray(running_cost, dtype=float)
    g = np.asarray(terminal_cost, dtype=float)
    k = p.shape[0]
    if q.shape != (k,) or g.shape != (k,) or horizon < 1 or not 0 <= settle <= horizon:
        raise ValueError(f'costs must be ({k},), horizon >= 1 and 0 <= settle <= horizon, '
                         f'got {q.shape}, {g.shape}, {horizon}, {settle}')
    if np.any(np.isnan(q)) or np.any(np.isnan(g)):
        raise ValueError('costs contain NaN')
    with np.errstate(divide='ignore'):
        log_p = np.log(p.data)
    value = np.empty((horizon + 1, k))
    kernels.backward(p.indptr, p.indices, p.data, log_p, q, g, int(horizon), int(settle),
                     value)
    return KLPolicy(p, log_p, q, value, g, int(settle))
