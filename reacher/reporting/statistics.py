"""Statistics of the field for a few runs per algorithm on one task (Agarwal et al. 2021, "Deep RL
at the edge of the statistical precipice"; its library rliable): the interquartile mean with a
stratified-bootstrap interval, the probability of improvement of one algorithm over another, and
performance profiles; and a Student-t interval of the mean, which at n = 5 is the honest one
where a percentile bootstrap of the mean is too narrow.

Written here rather than taken from rliable: on one task its stratified bootstrap is the bootstrap
over runs, and the library pins ``arch < 8`` (with statsmodels and scipy) for these few lines.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

RESAMPLES: int = 10_000
"""Bootstrap resamples (rliable's default 2 000; more, as they cost nothing here)."""


def iqm(values: np.ndarray | list[float]) -> float:
    """The interquartile mean: the mean of the values left when the lowest and the highest ⌊n/4⌋
    are dropped (rliable's, ``scipy.stats.trim_mean`` at 0.25)."""
    x = np.sort(np.asarray(values, dtype=float))
    cut = len(x) // 4
    return float(x[cut:len(x) - cut].mean())


def bootstrap(values: np.ndarray | list[float], statistic: str = "iqm", resamples: int = RESAMPLES,
              confidence: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile interval of the ``statistic`` (``"iqm"`` or ``"mean"``) over runs resampled with
    replacement (on one task, rliable's stratified bootstrap)."""
    x = np.asarray(values, dtype=float)
    if len(x) < 2:
        return (math.nan, math.nan)
    draws = np.sort(x[np.random.default_rng(seed).integers(0, len(x), size=(resamples, len(x)))], axis=1)
    cut = len(x) // 4 if statistic == "iqm" else 0
    stats = draws[:, cut:len(x) - cut].mean(axis=1)
    tail = (1 - confidence) / 2 * 100
    return float(np.percentile(stats, tail)), float(np.percentile(stats, 100 - tail))


def probability_of_improvement(x: np.ndarray | list[float], y: np.ndarray | list[float]) -> float:
    """P(X > Y) + ½ P(X = Y) for a run X of one algorithm and a run Y of the other (the
    Mann-Whitney U over n·m, rliable's definition)."""
    a, b = np.asarray(x, dtype=float)[:, None], np.asarray(y, dtype=float)[None, :]
    return float(((a > b) + 0.5 * (a == b)).mean())


def improvement_interval(x: np.ndarray | list[float], y: np.ndarray | list[float], resamples: int = RESAMPLES,
                         confidence: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile interval of :func:`probability_of_improvement`, both algorithms' runs resampled."""
    a, b = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    rng = np.random.default_rng(seed)
    ra = a[rng.integers(0, len(a), (resamples, len(a)))][:, :, None]
    rb = b[rng.integers(0, len(b), (resamples, len(b)))][:, None, :]
    stats = ((ra > rb) + 0.5 * (ra == rb)).mean(axis=(1, 2))
    tail = (1 - confidence) / 2 * 100
    return float(np.percentile(stats, tail)), float(np.percentile(stats, 100 - tail))


def performance_profile(values: np.ndarray | list[float], thresholds: np.ndarray) -> np.ndarray:
    """The share of runs whose score is above each threshold τ (rliable's run-score distribution)."""
    x = np.asarray(values, dtype=float)
    return (x[None, :] > np.asarray(thresholds, dtype=float)[:, None]).mean(axis=1)


def student_t_quantile(p: float, df: int) -> float:
    """The ``p`` quantile (p > ½) of Student's t with ``df`` degrees of freedom: bisection on its
    CDF, integrated from the density by Simpson's rule (4 decimals; no scipy here)."""
    if not (0.5 < p < 1 and df >= 1):
        raise ValueError(f"p={p!r}, df={df!r}; expected ½ < p < 1 and df ≥ 1")
    log_norm = math.lgamma((df + 1) / 2) - math.lgamma(df / 2) - 0.5 * math.log(df * math.pi)

    def cdf(t: float) -> float:
        grid = np.linspace(0.0, t, 2001)
        density = np.exp(log_norm - (df + 1) / 2 * np.log1p(grid ** 2 / df))
        h = t / 2000
        return 0.5 + h / 3 * (density[0] + density[-1] + 4 * density[1:-1:2].sum() + 2 * density[2:-1:2].sum())

    low, high = 0.0, 1.0
    while cdf(high) < p:
        low, high = high, high * 2
    for _ in range(60):
        middle = (low + high) / 2
        low, high = (middle, high) if cdf(middle) < p else (low, middle)
    return (low + high) / 2


def t_interval(values: np.ndarray | list[float], confidence: float = 0.95) -> tuple[float, float]:
    """mean ± t·SD/√n: the interval of the mean under normal scores (NaN for fewer than 2 runs)."""
    x = np.asarray(values, dtype=float)
    if len(x) < 2:
        return (math.nan, math.nan)
    half = student_t_quantile(1 - (1 - confidence) / 2, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))
    return float(x.mean() - half), float(x.mean() + half)


def field_statistics(scores: dict[str, np.ndarray | list[float]]) -> pd.DataFrame:
    """One row per algorithm of ``scores`` (label → one score per run): n, mean with its t-interval,
    IQM with its stratified-bootstrap interval, median."""
    rows = []
    for label, values in scores.items():
        x = np.asarray(values, dtype=float)
        t_low, t_high = t_interval(x)
        b_low, b_high = bootstrap(x)
        rows.append({"experiment": label, "n": len(x), "mean": x.mean() if len(x) else math.nan,
                     "t 95 % low": t_low, "t 95 % high": t_high, "IQM": iqm(x) if len(x) else math.nan,
                     "IQM 95 % low": b_low, "IQM 95 % high": b_high,
                     "median": float(np.median(x)) if len(x) else math.nan})
    return pd.DataFrame(rows)


def improvement_table(scores: dict[str, np.ndarray | list[float]]) -> pd.DataFrame:
    """P(X > Y) with its bootstrap interval for each ordered pair of algorithms with runs."""
    rows = []
    labels = [label for label, values in scores.items() if len(values)]
    for i, x in enumerate(labels):
        for y in labels[i + 1:]:
            low, high = improvement_interval(scores[x], scores[y])
            rows.append({"X": x, "Y": y, "P(X > Y)": probability_of_improvement(scores[x], scores[y]),
                         "95 % low": low, "95 % high": high})
    return pd.DataFrame(rows, columns=["X", "Y", "P(X > Y)", "95 % low", "95 % high"])


def run_scores(marked: pd.DataFrame, column: str) -> dict[str, np.ndarray]:
    """label → one score per run of ``marked`` (:func:`reacher.reporting.success.marked_scores`):
    the mean of ``column`` over each run's tests, success in %."""
    values = marked.assign(success=100 * marked["success_rate"])
    return {label: group.groupby("run", sort=True)[column].mean().to_numpy()
            for label, group in values.groupby("label", sort=False)}


def ordering_tables(marked: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """For the algorithms of ``marked``: their success and direct reach by :func:`field_statistics`
    (column ``measure``), and for each pair and measure P(X > Y) with its interval and the
    permutation p of the difference of the means."""
    from reacher.reporting.tables import permutation_p_value

    fields, pairs = [], []
    for measure in ("success", "direct reach"):
        scores = {label: x[~np.isnan(x)] for label, x in run_scores(marked, measure).items()}
        fields.append(field_statistics(scores).assign(measure=measure))
        pair = improvement_table(scores)
        pair["permutation p"] = [permutation_p_value(scores[x], scores[y]) for x, y in zip(pair["X"], pair["Y"])]
        pairs.append(pair.assign(measure=measure))
    field = pd.concat(fields, ignore_index=True)
    return field[["measure", *field.columns.drop("measure")]], pd.concat(pairs, ignore_index=True)


def performance_profiles(marked: pd.DataFrame, profile: str) -> Figure:
    """The share of runs above each success level (left) and direct-reach level (right), one line
    per algorithm, n in the legend (rliable's performance profiles, on one task)."""
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    levels = np.linspace(0, 100, 201)
    for ax, measure in zip(axes, ("success", "direct reach")):
        for label, x in run_scores(marked, measure).items():
            x = x[~np.isnan(x)]
            if len(x):
                ax.step(levels, performance_profile(x, levels), where="post", label=f"{label} (n = {len(x)})")
        ax.set(xlabel=f"{measure} τ (%)", title=f"runs with {measure} above τ ({profile})")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        else:  # records made before the per-episode steps that direct reach needs
            ax.text(0.5, 0.5, "not recorded", transform=ax.transAxes, ha="center", va="center")
    axes[0].set_ylabel("share of runs")
    figure.tight_layout()
    return figure


__all__ = ["RESAMPLES", "ordering_tables", "performance_profiles", "run_scores", "bootstrap", "field_statistics",
           "improvement_interval", "improvement_table", "iqm", "performance_profile", "probability_of_improvement",
           "student_t_quantile", "t_interval"]
