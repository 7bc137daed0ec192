"""KL backward pass: the kernel against the log-domain kernel it replaced, same run (issue 13).

  .venv/bin/python bench/kl_backward.py MODEL.npz [--repeat 9]

The kernel (``core.control.kernels.backward``) carries the desirabilities z = exp(-v) as a
mantissa and a binary exponent, so z_t = exp(-c) P z_t+1 is multiplications and additions
with no exp or log in the loop, and takes v = -(log m + e log 2) at the end with numpy. The
reference here is the log-domain kernel it replaced (until 2026-12-17): one exp and one log
per state and step, after shifting by the cheapest state, and a log-sum-exp over the row for
the rows whose successors all lie more than 745 nats above it (about half of them on the
main job's model). Both are checked to agree (relative 1e-12, the same unreachable states)
before the timings: best and median of ``--repeat`` interleaved runs into one output table,
one core, the planner's defaults (T = 1000, settle 150) at one and two windings, H_ref 0.35 m.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from klwind_ros.core.control import kernels  # noqa: E402
from klwind_ros.core.control.config import PlannerConfig  # noqa: E402
from klwind_ros.core.control.klcontrol import quadratic_costs  # noqa: E402
from klwind_ros.core.learning.passes import EXP_ZERO, row_lse  # noqa: E402
from klwind_ros.data import model_file  # noqa: E402

TINY = 1e-280      # the reference's threshold for its log-sum-exp rows


@njit(cache=True, nogil=True)
def backward_log_domain(indptr, indices, data, log_p, running_cost, terminal_cost, horizon,
                        settle, value):
    """The kernel before 2026-12-17, the reference: each step shifts the desirabilities
    exp(-v) by the smallest finite v, so one exp per state and one product over the
    non-zeros do the work; a row whose shifted sum falls below ``TINY`` (all its successors
    far costlier than the cheapest state) is recomputed exactly by a log-sum-exp over its
    non-zeros."""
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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('model', type=Path)
    p.add_argument('--repeat', type=int, default=9)
    args = p.parse_args(argv)
    model = model_file.load(args.model)
    mat = model.hmm.transmat_.tocsr()
    mat.sort_indices()
    with np.errstate(divide='ignore'):
        log_p = np.log(mat.data)
    cfg = PlannerConfig()
    T, S = cfg.horizon, cfg.settle_ticks
    print(f'K = {mat.shape[0]}, {mat.nnz} transitions, T = {T}, settle {S}; best of '
          f'{args.repeat}, interleaved, one core\n')
    print('| case | log-domain kernel (reference), best / median (ms) | kernel, best / median '
          '(ms) | speed-up (best) | max rel. difference |')
    print('|---|---|---|---|---|')
    for windings, level in ((1, 'single'), (2, 'double')):
        q, g = quadratic_costs(model.state_hand_distance_m, model.state_gli, 0.35,
                               model.levels[level], cfg.weight_hand, cfg.weight_gli,
                               cfg.weight_gli_running)
        # one output table for both (two would not share the cache as one solve's does)
        out = np.empty((T + 1, mat.shape[0]))
        args_ = (mat.indptr, mat.indices, mat.data, log_p, q, g, T, S, out)
        backward_log_domain(*args_)                      # compile both, keep the results
        ref = out.copy()
        kernels.backward(*args_)
        new = out.copy()
        times_ref, times_new = [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            backward_log_domain(*args_)
            times_ref.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            kernels.backward(*args_)
            times_new.append(time.perf_counter() - t0)
        fin = np.isfinite(ref)
        rel = np.abs(new[fin] - ref[fin]) / np.maximum(np.abs(ref[fin]), 1.0)
        if not np.array_equal(fin, np.isfinite(new)) or rel.max() > 1e-12:
            print(f'error: the two passes disagree ({rel.max():.1e})', file=sys.stderr)
            return 1
        r, n = min(times_ref), min(times_new)
        print(f'| {windings}:0.35 | {1e3 * r:.1f} / {1e3 * np.median(times_ref):.1f} | '
              f'{1e3 * n:.1f} / {1e3 * np.median(times_new):.1f} | {r / n:.2f}x | '
              f'{rel.max():.1e} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
