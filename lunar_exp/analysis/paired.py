"""Two policies compared on the same test episodes: a statistic of each over its seeds'
episodes, their difference, a paired bootstrap interval and a verdict (docs/ablation.md).

Values are arrays (seeds, episodes): column e of both is test episode e (the same drawn
landing), each row one training seed. A statistic pools its rows: T(X) = stat(X.ravel()).
Every bootstrap replicate draws the episodes with replacement once, for both policies (the
pairing), and each policy's seeds with replacement on their own (its training runs are
independent draws), and takes the difference of T on the drawn values.
"""
from __future__ import annotations

import numpy as np

VERDICTS = ("worse", "better", "not separable")


def _p95(x, axis=None):
    return np.quantile(x, 0.95, axis=axis)


STATISTICS = {"mean": np.mean, "median": np.median, "p95": _p95}


def statistic(name: str, values: np.ndarray, axis=None) -> np.ndarray:
    return STATISTICS[name](values, axis=axis)


def paired_bootstrap(a: np.ndarray, b: np.ndarray, stat: str, replicates: int = 2000,
                     seed: int = 0, level: float = 0.95) -> dict:
    """T(a) - T(b) and its percentile interval at `level` over `replicates` paired bootstrap
    replicates (module docstring); a, b: (seeds, episodes), the same episodes in the same
    columns. Deterministic for a seed."""
    a, b = np.atleast_2d(np.asarray(a, float)), np.atleast_2d(np.asarray(b, float))
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"paired values need the same episodes: {a.shape[1]} against "
                         f"{b.shape[1]}")
    rng = np.random.default_rng(seed)
    n_ep = a.shape[1]
    diffs = np.empty(replicates)
    # in chunks: a replicate holds seeds x episodes values of each policy
    chunk = max(1, 2_000_000 // (n_ep * max(len(a), len(b))))
    for start in range(0, replicates, chunk):
        n = min(chunk, replicates - start)
        ep = rng.integers(0, n_ep, (n, n_ep))
        sa = rng.integers(0, len(a), (n, len(a)))
        sb = rng.integers(0, len(b), (n, len(b)))
        ta = statistic(stat, a[sa[:, :, None], ep[:, None, :]].reshape(n, -1), axis=1)
        tb = statistic(stat, b[sb[:, :, None], ep[:, None, :]].reshape(n, -1), axis=1)
        diffs[start:start + n] = ta - tb
    low, high = np.quantile(diffs, [(1 - level) / 2, (1 + level) / 2])
    return {"diff": float(statistic(stat, a.ravel()) - statistic(stat, b.ravel())),
            "low": float(low), "high": float(high)}


def verdict(low: float, high: float, higher_is_better: bool) -> str:
    """worse or better when the whole interval lies on that side of 0, else not separable."""
    if low > 0 or high < 0:
        return "better" if (low > 0) == higher_is_better else "worse"
    return "not separable"
