r"""Statistics of the evaluation: per-condition summaries, bootstrap intervals, significance tests.

An *episodes* table has one row per episode with the columns ``policy`` (the algorithm's label),
``model`` (one trained model, i.e. one training seed, of that policy), the condition columns
(``trajectory``, ``bound``, ``mass_scale`` ...), ``episode``, ``cost`` (total :math:`c_\text{user}`),
``failed`` and ``length``.

Per condition and policy, :func:`summarize` reports over the :math:`n` episodes (of all its models)

.. math::

    \bar C = \tfrac1n \sum_i C_i,\quad s = \sqrt{\tfrac{1}{n-1}\sum_i (C_i-\bar C)^2},\quad
    \text{median},\quad \text{failure rate} = \tfrac1n \sum_i \mathbb 1[\text{failed}_i],

and a 95 % percentile-bootstrap interval of :math:`\bar C` (:func:`scipy.stats.bootstrap`, seeded).
:func:`seed_summary` averages per model first and bootstraps over the models (training seeds) with
:func:`over_seeds`, which also serves a table that already holds one row per seed;
:func:`difference_ci` bootstraps the difference of two algorithms' means over their own seeds; and
:func:`compare` tests algorithms against each other: Welch's t-test on the per-seed means when both
have at least two seeds, otherwise the Wilcoxon signed-rank test on the paired per-episode costs (the
pairing is valid because of common random numbers).
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations

import numpy as np
import pandas as pd
import scipy.stats

__all__ = [
    "METRIC_COLUMNS",
    "bootstrap_ci",
    "compare",
    "condition_columns",
    "difference_ci",
    "over_seeds",
    "seed_summary",
    "summarize",
    "welch_p",
]

METRIC_COLUMNS = ("episode", "reset_seed", "cost", "failed", "length", "model")


def condition_columns(episodes: pd.DataFrame) -> list[str]:
    """The columns that define a condition (everything except the metrics, the model and the policy)."""
    return [c for c in episodes.columns if c not in (*METRIC_COLUMNS, "policy")]


def bootstrap_ci(values: np.ndarray, confidence: float = 0.95, seed: int = 0, n_resamples: int = 2000):
    """Percentile-bootstrap interval of the mean; ``(mean, mean)`` for fewer than 2 distinct values."""
    values = np.asarray(values, dtype=np.float64)
    if len(values) < 2 or np.ptp(values) == 0:
        m = float(np.mean(values)) if len(values) else float("nan")
        return m, m
    res = scipy.stats.bootstrap(
        (values,),
        np.mean,
        confidence_level=confidence,
        n_resamples=n_resamples,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def summarize(episodes: pd.DataFrame, confidence: float = 0.95, seed: int = 0) -> pd.DataFrame:
    """Mean, std, median, failure rate and a bootstrap CI of the mean per condition and policy."""
    if episodes.empty:
        raise ValueError("no episodes to summarize")
    keys = [*condition_columns(episodes), "policy"]
    rows = []
    for key, group in episodes.groupby(keys, sort=False, dropna=False):
        cost = group["cost"].to_numpy(dtype=np.float64)
        low, high = bootstrap_ci(cost, confidence, seed)
        rows.append(
            {
                **dict(zip(keys, key if isinstance(key, tuple) else (key,), strict=True)),
                "n_models": int(group["model"].nunique()),
                "n_episodes": len(cost),
                "mean": float(np.mean(cost)),
                "std": float(np.std(cost, ddof=1)) if len(cost) > 1 else 0.0,
                "median": float(np.median(cost)),
                "ci_low": low,
                "ci_high": high,
                "failure_rate": float(group["failed"].mean()),
            }
        )
    return pd.DataFrame(rows)


def over_seeds(
    per_seed: pd.DataFrame, keys: Sequence[str], value: str, confidence: float = 0.95, seed: int = 0
) -> pd.DataFrame:
    """Per ``keys``: the mean over rows (one row per training seed) of ``value``, its std and bootstrap CI.

    Seeds are the unit of replication: each row is one trained model's number (its mean cost, say), and
    the interval resamples those rows, in the order they come.
    """
    rows = []
    for key, group in per_seed.groupby(list(keys), sort=False, dropna=False):
        values = group[value].to_numpy(dtype=np.float64)
        low, high = bootstrap_ci(values, confidence, seed)
        rows.append(
            {
                **dict(zip(keys, key if isinstance(key, tuple) else (key,), strict=True)),
                "n_seeds": len(values),
                "mean_over_seeds": float(np.mean(values)),
                "std_over_seeds": float(np.std(values, ddof=1)) if len(values) > 1 else 0.0,
                "ci_low": low,
                "ci_high": high,
            }
        )
    return pd.DataFrame(rows)


def seed_summary(episodes: pd.DataFrame, confidence: float = 0.95, seed: int = 0) -> pd.DataFrame:
    """Across training seeds: the mean over models of each model's mean cost, with a bootstrap CI."""
    keys = [*condition_columns(episodes), "policy"]
    per_model = episodes.groupby([*keys, "model"], sort=False, dropna=False)["cost"].mean().reset_index()
    return over_seeds(per_model, keys, "cost", confidence, seed)


def difference_ci(
    a: np.ndarray, b: np.ndarray, confidence: float = 0.95, seed: int = 0, n_resamples: int = 10_000
) -> tuple[float, float]:
    """Percentile-bootstrap interval of ``mean(a) - mean(b)``, each resampled over its own values.

    :func:`scipy.stats.bootstrap` with two independent samples; NaNs for fewer than 2 values on a side.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if len(a) < 2 or len(b) < 2:
        return float("nan"), float("nan")
    res = scipy.stats.bootstrap(
        (a, b),
        lambda x, y, axis: np.mean(x, axis=axis) - np.mean(y, axis=axis),
        paired=False,
        vectorized=True,
        confidence_level=confidence,
        n_resamples=n_resamples,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def welch_p(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided p-value of Welch's t-test; NaN for fewer than 2 values on a side or no spread at all."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if len(a) < 2 or len(b) < 2 or (np.ptp(a) == 0 and np.ptp(b) == 0):
        return float("nan")
    return float(scipy.stats.ttest_ind(a, b, equal_var=False).pvalue)


def compare(episodes: pd.DataFrame, policies: Sequence[str] | None = None) -> pd.DataFrame:
    """Pairwise significance tests between policies, per condition (two-sided p-values).

    Welch's t-test on per-seed mean costs where both policies have at least two models; otherwise the
    Wilcoxon signed-rank test on per-episode costs paired by ``episode`` (common random numbers).
    """
    conditions = condition_columns(episodes)
    names = list(policies) if policies is not None else list(dict.fromkeys(episodes["policy"]))
    rows = []
    groups = episodes.groupby(conditions, sort=False, dropna=False) if conditions else [((), episodes)]
    for key, group in groups:
        cond = dict(zip(conditions, key if isinstance(key, tuple) else (key,), strict=True))
        for a, b in combinations(names, 2):
            ga, gb = group[group["policy"] == a], group[group["policy"] == b]
            if ga.empty or gb.empty:
                continue
            ma = ga.groupby("model")["cost"].mean().to_numpy()
            mb = gb.groupby("model")["cost"].mean().to_numpy()
            if len(ma) >= 2 and len(mb) >= 2:
                test = "welch_t_over_seeds"
                stat, p = scipy.stats.ttest_ind(ma, mb, equal_var=False)
            else:
                test = "wilcoxon_paired_episodes"
                pa = ga.groupby("episode")["cost"].mean()
                pb = gb.groupby("episode")["cost"].mean()
                common = pa.index.intersection(pb.index)
                diff = pa[common].to_numpy() - pb[common].to_numpy()
                if len(diff) == 0 or np.all(diff == 0):
                    stat, p = 0.0, 1.0
                else:
                    stat, p = scipy.stats.wilcoxon(pa[common].to_numpy(), pb[common].to_numpy())
            rows.append(
                {
                    **cond,
                    "policy_a": a,
                    "policy_b": b,
                    "test": test,
                    "mean_a": float(ga["cost"].mean()),
                    "mean_b": float(gb["cost"].mean()),
                    "statistic": float(stat),
                    "p_value": float(p),
                }
            )
    return pd.DataFrame(rows)
