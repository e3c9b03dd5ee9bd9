"""Aggregate statistics over runs (Agarwal et al., 2021): the interquartile mean (IQM) and
95% stratified bootstrap confidence intervals, in numpy."""

from __future__ import annotations

import numpy as np


def iqm(scores: np.ndarray, axis: int | tuple[int, ...] | None = None) -> np.ndarray:
    """Mean of the middle 50% of ``scores`` (the lowest and highest 25% cut, rounding the cut
    down, as scipy.stats.trim_mean(x, 0.25)), over ``axis`` (all axes by default)."""
    x = np.asarray(scores, dtype=np.float64)
    if axis is None:
        x, axis = x.reshape(-1), 0
    axes = (axis,) if isinstance(axis, int) else tuple(axis)
    axes = tuple(a % x.ndim for a in axes)
    rest = [a for a in range(x.ndim) if a not in axes]
    x = np.transpose(x, rest + list(axes)).reshape(*[x.shape[a] for a in rest], -1)
    n = x.shape[-1]
    if n == 0:
        raise ValueError("iqm of an empty array")
    cut = int(0.25 * n)
    return np.sort(x, axis=-1)[..., cut:n - cut].mean(-1)


def stratified_bootstrap_ci(scores: np.ndarray, reps: int = 2000, confidence: float = 0.95,
                            seed: int = 0) -> tuple[float, float, float]:
    """IQM and its percentile bootstrap CI for scores [runs, tasks].

    Each bootstrap replicate resamples the runs with replacement separately within each task
    (stratified by task) and takes the IQM over all resampled scores.
    Returns (iqm, low, high).
    """
    x = np.asarray(scores, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"scores must be [runs, tasks] with at least one run; got shape {x.shape}")
    runs, tasks = x.shape
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, runs, size=(reps, runs, tasks))
    boot = x[idx, np.arange(tasks)[None, None, :]]  # [reps, runs, tasks]
    values = iqm(boot.reshape(reps, -1), axis=1)
    alpha = 100 * (1 - confidence) / 2
    low, high = np.percentile(values, [alpha, 100 - alpha])
    return float(iqm(x)), float(low), float(high)


def bootstrap_band(curves: np.ndarray, reps: int = 2000, confidence: float = 0.95,
                   seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Pointwise 95% bootstrap band of the IQM of learning curves [seeds, points] -> (low, high)
    [points] each: every replicate resamples the seeds with replacement (the same draws as
    :func:`stratified_bootstrap_ci` on one point's scores)."""
    x = np.asarray(curves, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"curves must be [seeds, points] with at least one seed; got shape {x.shape}")
    seeds = x.shape[0]
    idx = np.random.default_rng(seed).integers(0, seeds, size=(reps, seeds))
    values = iqm(x[idx], axis=1)  # [reps, points]
    alpha = 100 * (1 - confidence) / 2
    low, high = np.percentile(values, [alpha, 100 - alpha], axis=0)
    return low, high
