"""SparseGaussianHMM against hmmlearn, EM's guarantees, Viterbi, bad parameters."""
import itertools
import warnings

import numpy as np
import pytest
import scipy.sparse as sp

from klwind_ros.core.learning.hmm import NEGLIGIBLE, SparseGaussianHMM
from klwind_ros.core.learning.hmm_init import init_from_sequences

hmmlearn = pytest.importorskip('hmmlearn.hmm', reason='hmmlearn is the reference (setup.sh)')


def random_problem(rng, k, d, cov, n=(200, 300, 150), sparse=False):
    X = rng.normal(size=(sum(n), d))
    X[len(X) // 3: 2 * len(X) // 3] += 1.5
    start = rng.dirichlet(np.ones(k))
    transmat = rng.dirichlet(np.ones(k), size=k)
    if sparse:                  # most transitions impossible, as in the trainer's models
        keep = rng.random((k, k)) < 0.2
        keep[np.arange(k), np.arange(k)] = True
        keep[np.arange(k), (np.arange(k) + 1) % k] = True
        transmat = np.where(keep, transmat, 0.0)
        transmat /= transmat.sum(axis=1, keepdims=True)
    means = rng.normal(size=(k, d))
    if cov == 'diag':
        covars = rng.uniform(0.5, 2.0, size=(k, d))
    else:
        a = rng.normal(size=(k, d, d)) * 0.3
        covars = a @ a.transpose(0, 2, 1) + np.eye(d)
    return X, list(n), start, transmat, means, covars


def reference(k, cov, start, transmat, means, covars):
    ref = hmmlearn.GaussianHMM(n_components=k, covariance_type=cov, n_iter=1, init_params='',
                               params='stmc', covars_prior=0, covars_weight=1, means_weight=0,
                               implementation='log')
    ref.startprob_, ref.transmat_, ref.means_, ref.covars_ = start, transmat, means, covars
    return ref


def rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(a))


@pytest.mark.parametrize('sparse', [False, True], ids=['dense', 'sparse'])
@pytest.mark.parametrize('cov,k,d', [('diag', 50, 4), ('diag', 8, 14), ('full', 12, 3)])
def test_loglik_and_one_em_step_equal_hmmlearn(cov, k, d, sparse):
    """Log-likelihood to 1e-12 relative, one EM step's parameters to 1e-9 (the README's
    figures), on dense transition matrices and on sparse ones (most entries zero)."""
    rng = np.random.default_rng(k)
    X, lengths, *params = random_problem(rng, k, d, cov, sparse=sparse)
    ref = reference(k, cov, *params)
    ours = SparseGaussianHMM(k, cov, covars_prior=0.0).set_params(*params)
    if sparse:
        assert ours.transmat_.nnz < 0.6 * k * k
    assert ours.score(X, lengths) == pytest.approx(ref.score(X, lengths), rel=1e-12)
    np.testing.assert_allclose(ours.posteriors(X, lengths), ref.predict_proba(X, lengths),
                               atol=1e-8)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')     # hmmlearn warns that one iteration is few
        ref.fit(X, lengths)
    ours.em_step(X, lengths)
    assert rel(ref.startprob_, ours.startprob_) < 1e-9
    assert rel(ref.transmat_, ours.transmat_.toarray()) < 1e-9
    assert rel(ref.means_, ours.means_) < 1e-9
    assert rel(ref._covars_, ours.covars_) < 1e-9


def test_viterbi_equals_hmmlearn_and_brute_force():
    rng = np.random.default_rng(7)
    X, lengths, *params = random_problem(rng, 5, 2, 'diag', n=(60,))
    ours = SparseGaussianHMM(5).set_params(*params)
    logprob, path = ours.viterbi(X)
    ref_logprob, ref_path = reference(5, 'diag', *params).decode(X, algorithm='viterbi')
    assert logprob == pytest.approx(ref_logprob, rel=1e-9)
    np.testing.assert_array_equal(path, ref_path)
    # brute force on a sparse 3-state chain over 6 samples
    start = np.array([0.6, 0.4, 0.0])
    trans = np.array([[0.7, 0.3, 0.0], [0.0, 0.5, 0.5], [0.2, 0.0, 0.8]])
    model = SparseGaussianHMM(3).set_params(start, trans, rng.normal(size=(3, 2)),
                                            np.ones((3, 2)))
    x = rng.normal(size=(6, 2))
    logb = model.log_emission(x)
    best = max(itertools.product(range(3), repeat=6), key=lambda p: (
        np.log(start[p[0]] + 1e-300) + logb[0, p[0]] + sum(
            np.log(trans[a, b] + 1e-300) + logb[t + 1, b] for t, (a, b) in
            enumerate(zip(p[:-1], p[1:])))))
    assert tuple(model.viterbi(x)[1]) == best


def sparse_problem(rng, k=40, d=3, n_seq=4, length=150):
    """Data from a left-to-right chain with skips, and a sparse model to fit it."""
    t = np.linspace(0, 1, length)
    seqs = [np.c_[np.sin(2 * np.pi * (t + 0.05 * s)), np.cos(2 * np.pi * t), t]
            + rng.normal(scale=0.05, size=(length, d)) for s in range(n_seq)]
    X = np.vstack(seqs)
    lengths = [length] * n_seq
    return X, lengths


def test_em_never_lowers_the_likelihood_and_keeps_zeros():
    rng = np.random.default_rng(3)
    X, lengths = sparse_problem(rng)
    model = init_from_sequences(X, lengths, 40, seed=1)
    pattern = model.transmat_.copy()
    pattern.data[:] = 1
    model.n_iter, model.tol = 15, -np.inf
    model.fit(X, lengths)
    history = np.array(model.monitor_.history)
    assert len(history) == 15
    assert np.all(np.diff(history) >= -1e-8 * np.abs(history[1:]))
    assert history[-1] > history[0] + 10
    support = model.transmat_.copy()
    support.data[:] = 1
    assert (support - support.multiply(pattern)).nnz == 0        # nothing outside the start
    assert model.transmat_.nnz <= pattern.nnz
    for array in (model.startprob_, model.transmat_.data, model.means_, model.covars_):
        assert np.all(np.isfinite(array))
    assert model.score(X, lengths) == pytest.approx(history[-1], rel=1e-3)


def test_filter_and_posteriors_are_distributions():
    rng = np.random.default_rng(4)
    X, lengths = sparse_problem(rng)
    model = init_from_sequences(X, lengths, 30, seed=0)
    alpha = model.filter(X[:150])
    gamma = model.posteriors(X, lengths)
    np.testing.assert_allclose(alpha.sum(axis=1), 1.0)
    np.testing.assert_allclose(gamma.sum(axis=1), 1.0)
    assert model.score(X, lengths) == pytest.approx(
        sum(model.score_sequence(x) for x in np.split(X, 4)))


def test_far_away_data_does_not_underflow_to_nan():
    """Emissions thousands of nats apart: the log-normalised filter stays finite."""
    rng = np.random.default_rng(5)
    means = rng.normal(size=(20, 14)) * 5
    model = SparseGaussianHMM(20).set_params(
        np.full(20, 0.05), sp.identity(20) * 0.5 + sp.diags(np.full(19, 0.5), 1)
        + sp.csr_matrix(([0.5], ([19], [0])), shape=(20, 20)), means, np.full((20, 14), 1e-3))
    x = means[[0, 1, 2, 3]] + 0.5
    assert np.isfinite(model.score_sequence(x))
    assert np.all(np.isfinite(model.posteriors(x)))


def test_a_state_visited_a_denormal_amount_keeps_its_parameters():
    """A state 38 standard deviations from all data gets posteriors near 1e-314: EM must
    treat it as not visited rather than divide by its denormal occupancy."""
    rng = np.random.default_rng(6)
    x = rng.normal(scale=0.01, size=(200, 1))
    model = SparseGaussianHMM(3, covars_prior=0.0).set_params(
        [0.5, 0.5, 0.0], [[0.8, 0.1, 0.1], [0.1, 0.8, 0.1], [0.3, 0.3, 0.4]],
        [[-0.1], [0.1], [38.0]], [[1.0], [1.0], [1.0]])
    posterior = model.posteriors(x)[:, 2]
    assert 0 < posterior.max() < 1e-300                 # denormal, not zero
    old_row = model.transmat_[2].toarray()
    model.em_step(x)
    np.testing.assert_array_equal(model.transmat_[2].toarray(), old_row)
    assert model.means_[2, 0] == 38.0
    assert np.all(np.isfinite(model.transmat_.data))


def test_impossible_sequence_is_reported():
    """Gaussians make every finite sample possible; one whose emission overflows is not."""
    model = SparseGaussianHMM(2).set_params([1.0, 0.0], [[1.0, 0.0], [0.0, 1.0]],
                                            [[0.0], [100.0]], [[1e-4], [1e-4]])
    with pytest.raises(FloatingPointError, match='sample 0'), np.errstate(over='ignore'):
        model.score_sequence(np.array([[1e200]]))      # its emission overflows to -inf


@pytest.mark.parametrize('change,match', [
    (lambda p: p.update(startprob=[0.5, 0.6]), 'startprob must be a distribution'),
    (lambda p: p.update(transmat=[[0.5, 0.4], [0.0, 1.0]]), r'rows \[0\] sum to \[0.9'),
    (lambda p: p.update(covars=[[1.0], [-1.0]]), 'must be > 0'),
    (lambda p: p.update(covars=[[1.0, 1.0], [1.0, 1.0]]), r'shape \(2, 1\)'),
    (lambda p: p.update(means=[[np.nan], [0.0]]), 'NaN'),
])
def test_bad_parameters_raise(change, match):
    params = dict(startprob=[0.5, 0.5], transmat=[[0.5, 0.5], [0.0, 1.0]],
                  means=[[0.0], [1.0]], covars=[[1.0], [1.0]])
    change(params)
    with pytest.raises(ValueError, match=match):
        SparseGaussianHMM(2).set_params(**params)
    with pytest.raises(ValueError, match='covariance_type'):
        SparseGaussianHMM(2, 'tied').set_params(startprob=[0.5, 0.5],
                                                transmat=[[0.5, 0.5], [0.0, 1.0]],
                                                means=[[0.0], [1.0]], covars=[[1.0], [1.0]])


@pytest.mark.parametrize('cov', ['diag', 'full'])
def test_log_emission_of_a_subset_is_the_marginal(cov):
    from scipy.stats import multivariate_normal
    rng = np.random.default_rng(11)
    X, _, start, transmat, means, covars = random_problem(rng, 4, 5, cov, n=(20,))
    model = SparseGaussianHMM(4, covariance_type=cov).set_params(start, transmat, means,
                                                                 covars)
    dims = [0, 2, 3]
    got = model.log_emission(X[:, dims], dims=dims)
    for k in range(4):
        full = np.diag(covars[k]) if cov == 'diag' else covars[k]
        ref = multivariate_normal(means[k, dims], full[np.ix_(dims, dims)]).logpdf(X[:, dims])
        np.testing.assert_allclose(got[:, k], ref, rtol=1e-10)


@pytest.mark.parametrize('seed', [4, 5])
def test_compiled_passes_equal_the_numpy_ones(seed):
    """The compiled passes give what the per-sample scipy passes they replaced gave
    (test/reference_passes.py), in their scaled and their log-domain forms."""
    import reference_passes as ref
    rng = np.random.default_rng(seed)
    X, lengths, *params = random_problem(rng, 12, 3, 'diag', sparse=True)
    hmm = SparseGaussianHMM(12, 'diag').set_params(*params)
    x = X[:lengths[0]]
    logb = hmm.log_emission(x)
    alpha_ref, scale_ref = ref.forward(hmm, logb)
    alpha, log_scale = hmm._forward(logb)
    np.testing.assert_allclose(alpha, alpha_ref, rtol=1e-12, atol=1e-300)
    assert rel(log_scale.sum(), scale_ref.sum()) < 1e-12
    gamma_scaled, trans_scaled = ref.smooth_scaled(hmm, logb, alpha_ref, scale_ref)
    gamma_log, trans_log = ref.smooth_log(hmm, logb, alpha_ref)
    gamma, trans = hmm._smooth(logb, alpha, log_scale, transitions=True)
    for g, tr in ((gamma_scaled, trans_scaled), (gamma_log, trans_log)):
        np.testing.assert_allclose(gamma, g, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(trans, tr, rtol=1e-9, atol=1e-9)
    assert trans.sum() == pytest.approx(len(x) - 1)


def test_the_log_domain_step_of_the_backward_pass():
    """A step where the filter has all but ruled out the state that explains the future
    (its scaled beta would be 1e300) goes through the kernel's log-domain branch and still
    gives the exact posteriors of the sum over the two paths."""
    # state 0 is certain now, but it leads only to state 1, which explains the next sample
    # 800 nats worse than state 2 does; state 2 is reachable only from state 2
    transmat = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    start = np.array([1.0 - 1e-300, 0.0, 1e-300])
    logb = np.array([[0.0, 0.0, 0.0], [0.0, -800.0, 0.0]])
    hmm = SparseGaussianHMM(3, 'diag').set_params(start, transmat, np.zeros((3, 1)),
                                                  np.ones((3, 1)))
    alpha, log_scale = hmm._forward(logb)
    assert logb[1, 2] - log_scale[1] > 650                 # the scaled step cannot hold it
    gamma, trans = hmm._smooth(logb, alpha.copy(), log_scale, transitions=True)
    # paths 0->1 (weight (1 - 1e-300) e^-800) and 2->2 (weight 1e-300): the second wins
    w01, w22 = np.log1p(-1e-300) - 800.0, np.log(1e-300)
    p01, p22 = np.exp(np.array([w01, w22]) - np.logaddexp(w01, w22))
    assert 0 < p01 < 1e-40
    np.testing.assert_allclose(gamma[0], [p01, 0.0, p22], rtol=1e-9)
    np.testing.assert_allclose(gamma[1], [0.0, p01, p22], rtol=1e-9)
    # the non-zeros in CSR order: 0 -> 1, 1 -> 1, 2 -> 2
    np.testing.assert_allclose(trans, [p01, 0.0, p22], rtol=1e-9)


def test_a_ruled_out_state_that_fits_better_does_not_overflow():
    """Two chains; the data sits on the one the start probabilities rule out, far (hundreds
    of standard deviations) from the other: the textbook scaled backward pass overflowed
    here; the posteriors stay distributions and EM goes on."""
    k = 4
    start = np.array([0.5, 0.5, 0.0, 0.0])
    transmat = np.array([[0.9, 0.1, 0, 0], [0.1, 0.9, 0, 0], [0, 0, 0.9, 0.1],
                         [0, 0, 0.1, 0.9]])
    means = np.array([[0.0], [0.3], [40.0], [40.3]])
    covars = np.full((k, 1), 0.01)
    x = np.full((300, 1), 38.0)                  # 20 sd from 2 and 3, 380 from 0 and 1
    hmm = SparseGaussianHMM(k, 'diag', n_iter=3, tol=-np.inf).set_params(
        start, transmat, means, covars)
    gamma = hmm.posteriors(x)
    assert np.all(np.isfinite(gamma)) and np.allclose(gamma.sum(axis=1), 1.0)
    hmm.fit(x)
    assert np.all(np.isfinite(hmm.means_)) and np.all(np.isfinite(hmm.transmat_.data))


def test_a_filter_that_underflows_to_a_few_states_equals_hmmlearn():
    """Trajectory-like data far from most of 300 tight states, as on the demonstrations:
    the filter keeps a few states per sample (the rest underflow to exact zeros, which the
    compiled forward pass skips) and the log-likelihood and one EM step still equal
    hmmlearn's, and the per-sample scipy passes they replaced."""
    import reference_passes as ref
    rng = np.random.default_rng(21)
    k, d = 300, 6
    path = np.cumsum(rng.normal(scale=0.3, size=(k, d)), axis=0)       # a chain of states
    means = path
    covars = np.full((k, d), 0.01)
    transmat = np.zeros((k, k))
    transmat[np.arange(k), np.arange(k)] = 0.8
    transmat[np.arange(k - 1), np.arange(1, k)] = 0.2
    transmat[k - 1, k - 1] = 1.0
    start = np.full(k, 1.0 / k)
    x = np.repeat(path, 3, axis=0)[:600] + rng.normal(scale=0.1, size=(600, d))
    hmm = SparseGaussianHMM(k, 'diag').set_params(start, transmat, means, covars)
    alpha, log_scale = hmm._forward(hmm.log_emission(x))
    assert np.mean(alpha > 0) < 0.05                    # the filter did underflow to zeros
    expected = reference(k, 'diag', start, transmat, means, covars)
    assert rel(hmm.score(x), expected.score(x)) < 1e-9
    assert rel(log_scale.sum(), ref.forward(hmm, hmm.log_emission(x))[1].sum()) < 1e-12
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        expected.fit(x)
    occupancy = hmm.posteriors(x).sum(axis=0)
    hmm.em_step(x)
    # states visited at all; below NEGLIGIBLE (here two, 1e-202 and 1e-316 samples) ours keep
    # their parameters on purpose and hmmlearn's divide by next to nothing (or by 0: NaN)
    seen = occupancy >= NEGLIGIBLE
    assert 150 < seen.sum() < k
    assert rel(hmm.means_[seen], expected.means_[seen]) < 1e-9
    assert rel(hmm.transmat_.toarray()[seen], expected.transmat_[seen]) < 1e-9


def test_kmeans_is_scipys_kmeans2_in_less_memory():
    """The initialisation's k-means gives scipy's kmeans2(minit='points') codes and labels,
    bit for bit, with the same generator."""
    from scipy.cluster.vq import kmeans2

    from klwind_ros.core.learning.hmm_init import kmeans
    data = np.random.default_rng(3).normal(size=(3000, 5))
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        codes, labels = kmeans2(data, 200, iter=10, minit='points',
                                seed=np.random.default_rng(7), missing='warn')
    got_codes, got_labels = kmeans(data, 200, 10, np.random.default_rng(7))
    assert np.array_equal(got_codes, codes) and np.array_equal(got_labels, labels)


def test_a_contribution_that_underflows_is_counted_once():
    """The forward pass scatters the prediction from the states with mass; a successor first
    reached through a product that underflows to 0 (1e-300 x 1e-30) and then through a real
    one is still one state: the scaled likelihood is the reference's, not 1.5 times it."""
    import reference_passes as ref
    eps = 1e-300
    start = np.array([eps, 1.0 - eps, 0.0])
    transmat = np.array([[1.0 - 1e-30, 0.0, 1e-30], [0.0, 0.5, 0.5], [0.0, 0.0, 1.0]])
    hmm = SparseGaussianHMM(3, 'diag').set_params(start, transmat, np.zeros((3, 1)),
                                                  np.ones((3, 1)))
    logb = np.zeros((2, 3))
    alpha, log_scale = hmm._forward(logb)
    alpha_ref, scale_ref = ref.forward(hmm, logb)
    np.testing.assert_allclose(log_scale, scale_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(alpha, alpha_ref, rtol=1e-12)
