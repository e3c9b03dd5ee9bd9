"""IQM and stratified bootstrap CIs against scipy and a direct resampling loop."""

import numpy as np
import pytest
from scipy import stats

from hepi.eval.stats import bootstrap_band, iqm, stratified_bootstrap_ci


@pytest.mark.parametrize("n", [4, 7, 10, 33])
def test_iqm_matches_scipy_trim_mean(n):
    x = np.random.default_rng(n).normal(size=n)
    assert iqm(x) == pytest.approx(stats.trim_mean(x, 0.25), rel=1e-12)


def test_iqm_over_axis():
    x = np.random.default_rng(0).normal(size=(5, 12))
    np.testing.assert_allclose(iqm(x, axis=1), [stats.trim_mean(r, 0.25) for r in x], rtol=1e-12)


def test_stratified_bootstrap_matches_direct_loop():
    rng = np.random.default_rng(1)
    scores = rng.normal(size=(6, 3)) + np.arange(3)
    est, low, high = stratified_bootstrap_ci(scores, reps=500, seed=7)
    # the same replicates, drawn and evaluated one at a time
    r = np.random.default_rng(7)
    idx = r.integers(0, 6, size=(500, 6, 3))
    vals = [stats.trim_mean(np.stack([scores[idx[k, :, t], t] for t in range(3)], 1).ravel(), 0.25)
            for k in range(500)]
    assert est == pytest.approx(stats.trim_mean(scores.ravel(), 0.25))
    assert (low, high) == pytest.approx(tuple(np.percentile(vals, [2.5, 97.5])))
    assert low <= est <= high


def test_ci_shrinks_with_more_runs_and_bad_shape():
    rng = np.random.default_rng(2)
    few = stratified_bootstrap_ci(rng.normal(size=(5, 1)))
    many = stratified_bootstrap_ci(rng.normal(size=(500, 1)))
    assert many[2] - many[1] < few[2] - few[1]
    with pytest.raises(ValueError, match="runs, tasks"):
        stratified_bootstrap_ci(np.zeros((2, 2, 2)))


def test_bootstrap_band_is_the_per_point_ci_and_brackets_the_iqm():
    rng = np.random.default_rng(3)
    curves = rng.normal(size=(7, 5)).cumsum(1)  # 7 seeds, 5 evaluation points
    low, high = bootstrap_band(curves, reps=500, seed=4)
    for j in range(curves.shape[1]):  # a second formula: the one-task CI of each point's scores
        value, lo, hi = stratified_bootstrap_ci(curves[:, j], reps=500, seed=4)
        assert np.isclose(low[j], lo) and np.isclose(high[j], hi) and lo <= value <= hi
    with pytest.raises(ValueError, match="seeds, points"):
        bootstrap_band(np.zeros(3))
