"""EM at the paper's scale: SparseGaussianHMM against hmmlearn, measured in the same run.

  .venv/bin/python bench/hmm_em.py [--states 2000] [--iterations 3] [--hmmlearn-samples 400]

Data: the ten shipped demonstrations, right-arm positions and velocities (14-dim), at 100 Hz
(every 10th sample, N about 10,000) and at 1 kHz (N about 100,000). Initial parameters:
init_from_sequences (k-means, temporal succession, 4 neighbours). hmmlearn's GaussianHMM
(implementation='log', dense transitions, the same initial parameters) runs one EM iteration
on the first ``--hmmlearn-samples`` samples; its time is scaled to N (it is linear in N).
Peak memory is the process's maximum resident set size.

``--peer``: dynamax's DiagonalGaussianHMM (JAX, compiled, float64; dense transitions: O(N K^2)
per pass) runs one EM iteration on the first demonstration from the same parameters, timed
after a first, compiling call and scaled to N; its log-likelihood of that demonstration is
compared with ours. Bench-only: ``.venv/bin/python -m pip install -r
bench/requirements-peer.txt``.
"""
from __future__ import annotations

import argparse
import resource
import sys
import time
import warnings
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros.core.learning.hmm_init import init_from_sequences  # noqa: E402
from klwind_ros.core.robot.joints import RIGHT_ARM  # noqa: E402
from klwind_ros.data import bagio  # noqa: E402


def load(step: int):
    xs = []
    for bag in sorted((REPO / 'bags').glob('demo_*')):
        s = bagio.read_joint_states(bag, RIGHT_ARM)
        xs.append(np.hstack([s.position, s.velocity])[::step])
    return np.vstack(xs), [len(x) for x in xs]


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def ours(X, lengths, k, iterations):
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')       # k-means: some clusters left empty
        model = init_from_sequences(X, lengths, k, seed=0)
    t_init = time.perf_counter() - t0
    model.n_iter, model.tol = iterations, -np.inf
    model.fit(X, lengths, progress=lambda i, ll, s: print(
        f'    iteration {i}: log-likelihood {ll:.1f}, {s:.2f} s', flush=True))
    seconds = model.monitor_.seconds
    # the first iteration also loads the compiled kernels and pages in the work buffers
    return model, t_init, float(np.mean(seconds[1:] if len(seconds) > 1 else seconds))


def hmmlearn_iteration(model, X, n_samples):
    from hmmlearn.hmm import GaussianHMM
    k = model.means_.shape[0]
    ref = GaussianHMM(n_components=k, covariance_type='diag', n_iter=1, init_params='',
                      params='stmc', covars_prior=0, covars_weight=1, means_weight=0,
                      implementation='log')
    ref.startprob_ = model.startprob_
    ref.transmat_ = model.transmat_.toarray()
    ref.means_, ref.covars_ = model.means_, model.covars_
    sub = X[:n_samples]
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        ref.fit(sub, [len(sub)])
    return time.perf_counter() - t0


def peer_iteration(model, x):
    """dynamax: seconds of one EM iteration on x (compiled already), and its log-likelihood
    of x under the initial parameters."""
    import jax
    jax.config.update('jax_enable_x64', True)
    import jax.numpy as jnp
    from dynamax.hidden_markov_model import DiagonalGaussianHMM
    k, d = model.means_.shape
    hmm = DiagonalGaussianHMM(k, d)
    params, props = hmm.initialize(
        initial_probs=jnp.asarray(model.startprob_),
        transition_matrix=jnp.asarray(model.transmat_.toarray()),
        emission_means=jnp.asarray(model.means_),
        emission_scale_diags=jnp.asarray(np.sqrt(model.covars_)))
    emissions = jnp.asarray(x)
    loglik = float(hmm.marginal_log_prob(params, emissions))
    hmm.fit_em(params, props, emissions, num_iters=1, verbose=False)    # compiles
    t0 = time.perf_counter()
    fitted, _ = hmm.fit_em(params, props, emissions, num_iters=1, verbose=False)
    jax.block_until_ready(fitted)
    return time.perf_counter() - t0, loglik


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--states', type=int, default=2000)
    parser.add_argument('--iterations', type=int, default=3)
    parser.add_argument('--hmmlearn-samples', type=int, default=400)
    parser.add_argument('--skip-1khz', action='store_true')
    parser.add_argument('--peer', action='store_true',
                        help='also dynamax (bench/requirements-peer.txt)')
    args = parser.parse_args()
    print(f'EM at K = {args.states}, numpy {np.__version__}')
    rows = []
    for label, step in (('100 Hz', 10), ('1 kHz', 1)):
        if step == 1 and args.skip_1khz:
            continue
        X, lengths = load(step)
        print(f'  {label}: N = {len(X)}, D = {X.shape[1]}, {len(lengths)} sequences', flush=True)
        iters = args.iterations if step == 10 else 2
        model, t_init, t_iter = ours(X, lengths, args.states, iters)
        row = {'data': label, 'N': len(X), 'K': model.means_.shape[0],
               'nnz': model.transmat_.nnz, 'init_s': t_init, 'iter_s': t_iter,
               'total_s': t_init + sum(model.monitor_.seconds), 'peak_mb': peak_mb(),
               'first_s': model.monitor_.seconds[0]}
        if step == 10:
            t_ref = hmmlearn_iteration(model, X, args.hmmlearn_samples)
            row['hmmlearn_iter_s'] = t_ref * len(X) / args.hmmlearn_samples
            print(f'    hmmlearn: {t_ref:.1f} s for one iteration on {args.hmmlearn_samples} '
                  f'samples, {row["hmmlearn_iter_s"]:.0f} s scaled to N', flush=True)
        if args.peer:
            x = X[:lengths[0]]
            with warnings.catch_warnings():
                warnings.simplefilter('ignore')
                fresh = init_from_sequences(X, lengths, args.states, seed=0)
            t_peer, ll_peer = peer_iteration(fresh, x)
            ll_ours = fresh.score(x)
            row['peer_iter_s'] = t_peer * len(X) / len(x)
            print(f'    dynamax: {t_peer:.2f} s for one iteration on {len(x)} samples, '
                  f'{row["peer_iter_s"]:.1f} s scaled to N; log-likelihood of the first '
                  f'demonstration {ll_peer:.3f} (ours {ll_ours:.3f}, relative difference '
                  f'{abs(ll_peer - ll_ours) / abs(ll_ours):.1e})', flush=True)
        rows.append(row)
    print('\n| data | N | K | transitions | init (s) | EM iteration (s) | hmmlearn iteration '
          '(s, scaled) | speed-up | dynamax iteration (s, scaled) | speed-up | peak memory '
          '(MB) |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for r in rows:
        cells = []
        for key in ('hmmlearn_iter_s', 'peer_iter_s'):
            ref = r.get(key)
            cells += [f'{ref:.1f}', f'{ref / r["iter_s"]:.0f}x'] if ref else ['-', '-']
        print(f'| {r["data"]} | {r["N"]} | {r["K"]} | {r["nnz"]} | {r["init_s"]:.1f} | '
              f'{r["iter_s"]:.2f} (first {r["first_s"]:.2f}) | ' + ' | '.join(cells)
              + f' | {r["peak_mb"]:.0f} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
