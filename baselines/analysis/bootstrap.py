"""The statistics of ``gait-env compare``: a bootstrap CI of a mean, paired wins, and the IQM over
training seeds with a stratified bootstrap CI (rliable's conventions, on ``scipy.stats``).

Every function takes plain arrays (one value per episode; a (training seed x episode) matrix for
the IQM) and returns a dict of floats; a fixed generator seed makes the same input give the same
numbers.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.stats

CONFIDENCE = 0.95
DEFAULT_RESAMPLES = 10_000
DEFAULT_BOOTSTRAP_SEED = 0
IQM_CUT = 0.25  # trimmed from each end: the interquartile mean
# Resamples of the stratified bootstrap drawn at a time (bounds the memory: chunk x seeds x episodes).
_IQM_CHUNK = 1000


def bootstrap_mean(
    values: Sequence[float] | np.ndarray,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_BOOTSTRAP_SEED,
    confidence: float = CONFIDENCE,
) -> dict[str, Any]:
    """The mean of ``values`` (n,) with its bootstrap CI (the values resampled with replacement).

    Returns ``{"mean", "low", "high", "n", "method"}``: non-finite values are dropped (``n``
    counts the rest); ``method`` is ``"BCa"``, ``"percentile"`` (where BCa is undefined),
    ``"constant"`` (all values equal: the CI is [value, value]) or None (fewer than 2 values: no CI,
    low and high nan).
    """
    x = np.asarray(values, dtype=float).reshape(-1)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"mean": math.nan, "low": math.nan, "high": math.nan, "n": 0, "method": None}
    mean = float(np.mean(x))
    if x.size < 2:
        return {"mean": mean, "low": math.nan, "high": math.nan, "n": 1, "method": None}
    if np.ptp(x) == 0:
        return {"mean": mean, "low": mean, "high": mean, "n": int(x.size), "method": "constant"}
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            # BCa warns (and gives nan) when its acceleration is undefined; the percentile follows.
            warnings.simplefilter("ignore")
            result = scipy.stats.bootstrap(
                (x,),
                np.mean,
                n_resamples=n_resamples,
                confidence_level=confidence,
                method=method,
                vectorized=True,
                rng=np.random.default_rng(seed),
            )
        low, high = float(result.confidence_interval.low), float(result.confidence_interval.high)
        if math.isfinite(low) and math.isfinite(high):
            return {"mean": mean, "low": low, "high": high, "n": int(x.size), "method": method}
    return {"mean": mean, "low": math.nan, "high": math.nan, "n": int(x.size), "method": None}


def paired_wins(returns: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(n,) per seed: 1 where ``returns`` beat ``reference``, 0.5 on a tie, 0 below (nan if either is)."""
    wins = np.where(returns > reference, 1.0, np.where(returns == reference, 0.5, 0.0))
    return np.where(np.isfinite(returns) & np.isfinite(reference), wins, math.nan)


def iqm(scores: np.ndarray | Sequence[float]) -> float:
    """The interquartile mean of all of ``scores`` pooled: the mean once the lowest and the highest
    25% are cut (``scipy.stats.trim_mean(scores, 0.25, axis=None)``, rliable's IQM)."""
    return float(scipy.stats.trim_mean(np.asarray(scores, dtype=float), IQM_CUT, axis=None))


def stratified_bootstrap_iqm(
    matrix: np.ndarray | Sequence[Sequence[float]],
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_BOOTSTRAP_SEED,
    confidence: float = CONFIDENCE,
) -> dict[str, Any]:
    """The IQM of a (training seed x episode) score matrix with a stratified bootstrap CI.

    ``matrix`` (S, E): row s holds the E episode returns of the learner trained with seed s.
    Each resample draws, independently for every row (the stratum: a training seed), E of that
    row's episodes with replacement, and takes the IQM of the S x E resampled scores pooled;
    the CI is the percentile interval of those IQMs (rliable's ``StratifiedBootstrap`` with
    the training seeds as its strata). Every seed thus keeps its weight in every resample.

    Returns ``{"iqm", "low", "high", "seeds", "episodes", "method"}`` (no CI, nan, with one episode
    per seed).
    """
    scores = np.asarray(matrix, dtype=float)
    if scores.ndim != 2 or scores.size == 0:
        raise ValueError(
            f"the score matrix must be (seeds, episodes) and non-empty, got shape {scores.shape}"
        )
    if not np.isfinite(scores).all():
        raise ValueError("the score matrix holds a non-finite score")
    n_seeds, n_episodes = scores.shape
    point = iqm(scores)
    out = {"iqm": point, "seeds": n_seeds, "episodes": n_episodes, "method": "stratified percentile"}
    if n_episodes < 2:
        return {**out, "low": math.nan, "high": math.nan, "method": None}
    rng = np.random.default_rng(seed)
    stats = np.empty(n_resamples)
    for start in range(0, n_resamples, _IQM_CHUNK):
        b = min(_IQM_CHUNK, n_resamples - start)
        picks = rng.integers(0, n_episodes, size=(b, n_seeds, n_episodes))  # within each row
        resampled = np.take_along_axis(np.broadcast_to(scores, (b, n_seeds, n_episodes)), picks, axis=2)
        stats[start : start + b] = scipy.stats.trim_mean(resampled.reshape(b, -1), IQM_CUT, axis=1)
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(stats, [tail, 100 - tail])
    return {**out, "low": float(low), "high": float(high)}
