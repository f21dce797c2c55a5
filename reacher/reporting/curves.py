"""Learning curves read from the records of runs that keep one (``diagnostics["curve"]``: tests and
diagnostics along the run), and their figures: the direct reach and the mean steps against the
environment steps, and the actor's saturation and action spread along the way."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from reacher.experiments.records import RunRecord
from reacher.learning.evaluation import CORNERS, direct_reach

REACH_DIRECT: float = 70.0
"""A run *reaches* at a curve point where its direct reach is at least this (in %) ..."""
REACH_STEPS: float = 200.0
"""... and its mean steps at most this: the best constant action takes about twice as many."""
CURVE_COLUMNS = ["experiment", "label", "run", "step", "success", "mean steps", "direct reach", "saturated share",
                 "action spread", "constant", "sign agreement", "training wall time"]


def curve_table(records: dict[str, list[RunRecord]], best: tuple[float, float] | None = None) -> pd.DataFrame:
    """One row per point of each run's curve (its early and final diagnostics included, those without
    a test): success and direct reach in % (the corners and ``best`` discounted, as in the tables),
    mean steps, the actor's saturated share and action spread, whether it acts as a constant, the
    critic's sign agreement. Runs without a curve give no rows."""
    constants = CORNERS + ((best,) if best is not None else ())
    rows = []
    for name, runs in records.items():
        for record in runs:
            diagnostics = record.diagnostics or {}
            if "curve" not in diagnostics:
                continue
            points = [diagnostics["early"], *diagnostics["curve"]]
            final = {**diagnostics["final"], **record.tests[0].to_dict(),
                     "training_wall_time": record.training_wall_time}
            for point in [*points, final]:
                reach = direct_reach(point, constants) if "episode_steps" in point else None
                rows.append({"experiment": name, "label": record.label, "run": record.run, "step": point["step"],
                             "success": 100 * point["success_rate"] if "success_rate" in point else np.nan,
                             "mean steps": point.get("mean_steps", np.nan),
                             "direct reach": 100 * reach[0] if reach else np.nan,
                             "saturated share": point["saturated_share"], "action spread": point["action_spread"],
                             "constant": point["constant"], "sign agreement": point["sign_agreement"],
                             "training wall time": point.get("training_wall_time", np.nan)})
    return pd.DataFrame(rows, columns=CURVE_COLUMNS)


def first_reach(curves: pd.DataFrame, direct: float = REACH_DIRECT, steps: float = REACH_STEPS) -> pd.DataFrame:
    """For each run of ``curves``: the first tested step at which its direct reach is at least
    ``direct`` % and its mean steps at most ``steps`` (NaN where it never is), with the training's
    wall time there, and its best direct reach."""
    tested = curves.dropna(subset=["direct reach"])
    rows = []
    for (label, run), group in tested.groupby(["label", "run"], sort=False):
        hit = group[(group["direct reach"] >= direct) & (group["mean steps"] <= steps)]
        rows.append({"experiment": label, "run": run, "steps to reach": hit["step"].min() if len(hit) else np.nan,
                     "wall time to reach (min)": hit["training wall time"].min() / 60 if len(hit) else np.nan,
                     "best direct reach": group["direct reach"].max(), "last step tested": group["step"].max()})
    return pd.DataFrame(rows, columns=["experiment", "run", "steps to reach", "wall time to reach (min)",
                                       "best direct reach", "last step tested"])


def reach_curves(curves: pd.DataFrame, profile: str, references: dict[str, float] | None = None) -> Figure:
    """Direct reach (left) and mean steps (right) against environment steps, one colour per
    experiment and one line per run, n in the legend; ``references``: horizontal lines of mean
    steps (the best constant action's, the Jacobian controller's)."""
    figure, (reach_ax, steps_ax) = plt.subplots(1, 2, figsize=(11, 4))
    tested = curves.dropna(subset=["direct reach"])
    for colour, (label, group) in zip(plt.cm.tab10.colors, tested.groupby("label", sort=False)):
        runs = group["run"].nunique()
        for i, (_, run) in enumerate(group.groupby("run")):
            legend = f"{label} (n = {runs})" if i == 0 else None
            reach_ax.plot(run["step"], run["direct reach"], color=colour, marker=".", label=legend, alpha=0.8)
            steps_ax.plot(run["step"], run["mean steps"], color=colour, marker=".", label=legend, alpha=0.8)
    for name, level in (references or {}).items():
        steps_ax.axhline(level, color="grey", ls="--", lw=1)
        steps_ax.annotate(name, (0.01, level), xycoords=("axes fraction", "data"), fontsize=7, color="grey",
                          va="bottom")
    reach_ax.axhline(REACH_DIRECT, color="grey", ls=":", lw=1)
    reach_ax.set(xlabel="environment steps", ylabel="direct reach (%)", ylim=(-2, 102),
                 title=f"direct reach on the test episodes ({profile})")
    steps_ax.set(xlabel="environment steps", ylabel="mean steps per test episode", ylim=(0, 1050),
                 title=f"mean steps ({profile}; a failed episode counts 1000)")
    _legend_below(figure, reach_ax)
    return figure


def saturation_curves(curves: pd.DataFrame, profile: str) -> Figure:
    """The actor's saturated share and action spread over the probe states against environment
    steps, one colour per experiment, one line per run; the spread's constant-action threshold dotted."""
    from reacher.learning.algorithms.diagnostics import CONSTANT_SPREAD

    figure, (saturated_ax, spread_ax) = plt.subplots(1, 2, figsize=(11, 4))
    for colour, (label, group) in zip(plt.cm.tab10.colors, curves.groupby("label", sort=False)):
        runs = group["run"].nunique()
        for i, (_, run) in enumerate(group.groupby("run")):
            legend = f"{label} (n = {runs})" if i == 0 else None
            saturated_ax.plot(run["step"], run["saturated share"], color=colour, marker=".", label=legend, alpha=0.8)
            spread_ax.plot(run["step"], run["action spread"], color=colour, marker=".", label=legend, alpha=0.8)
    spread_ax.axhline(CONSTANT_SPREAD, color="grey", ls=":", lw=1)
    saturated_ax.set(xlabel="environment steps", ylabel="share of probe frames, both actions saturated",
                     ylim=(-0.02, 1.02), title=f"saturation ({profile})")
    spread_ax.set(xlabel="environment steps", ylabel="action spread (the larger action SD across probe frames)",
                  title=f"action spread ({profile}; dotted: a constant)")
    _legend_below(figure, saturated_ax)
    return figure


def _legend_below(figure: Figure, ax: plt.Axes) -> None:
    """One legend for both panels, below them, where it covers no point."""
    handles, labels = ax.get_legend_handles_labels()
    rows = (len(labels) + 1) // 2
    figure.tight_layout(rect=(0, 0.045 * rows + 0.02, 1, 1))
    figure.legend(handles, labels, loc="lower center", ncol=2, fontsize=7, frameon=False)


def reach_sentences(table: pd.DataFrame, reached: pd.DataFrame, direct: float = REACH_DIRECT,
                    steps: float = REACH_STEPS) -> str:
    """For each experiment row of ``table`` (a :func:`reacher.reporting.success.reach_verdicts`
    table; references left out): how many of its runs reach by :func:`first_reach`'s measure, from
    which step, or its best direct reach where none does; its final mean steps, its runs acting as
    a constant and whether it reaches by the table's measure."""
    from reacher.reporting.success import CONSTANT_COLUMN, constant_caveat, constant_count

    parts = []
    for _, row in table[table["verdict"] != "reference"].iterrows():
        label, runs = row["experiment"], reached[reached["experiment"] == row["experiment"]]
        if row["n"] == 0:
            parts.append(f"{label}: no runs yet")
            continue
        hit = runs["steps to reach"].dropna()
        if runs.empty:
            curve = "no learning curve"
        elif len(hit):
            curve = (f"{len(hit)} of {len(runs)} runs reach (direct reach ≥ {direct:g} %, mean steps ≤ {steps:g}), "
                     f"the first after {int(hit.min()):,} steps")
        else:
            curve = (f"none of {len(runs)} runs reaches (direct reach ≥ {direct:g} %, mean steps ≤ {steps:g}); "
                     f"the best direct reach {runs['best direct reach'].max():.1f} % by step "
                     f"{int(runs['last step tested'].max()):,}")
        count = constant_count(row.get(CONSTANT_COLUMN, ""))
        constant = constant_caveat(count) if count else "its runs not diagnosed for a constant actor"
        parts.append(f"{label} (n = {row['n']}): {curve}; final mean steps {row['mean steps']:.0f}, "
                     f"{constant}; {row['reaches']}")
    return "; ".join(parts) + "." if parts else "No runs yet."


def saturation_sentence(thesis_records: dict[str, list[RunRecord]], curves: pd.DataFrame) -> str:
    """The final saturated share and action spread of the thesis' end-to-end runs (``thesis_records``,
    where their records are diagnosed) beside those of each experiment of ``curves``."""
    parts = []
    for runs in thesis_records.values():
        final = [r.diagnostics["final"] for r in runs
                 if (r.diagnostics or {}).get("final", {}).get("action_spread") is not None]
        if not runs:
            continue
        label = runs[0].label
        if not final:
            parts.append(f"{label}: its records predate the diagnostics")
            continue
        parts.append(f"{label}: saturated share {np.mean([d['saturated_share'] for d in final]):.2f}, spread "
                     f"{np.mean([d['action_spread'] for d in final]):.3f}, "
                     f"{sum(d['constant'] for d in final)} of {len(final)} acting as a constant"
                     + (f" ({len(runs) - len(final)} not diagnosed)" if len(final) < len(runs) else ""))
    last = curves.sort_values("step").groupby(["label", "run"], sort=False).tail(1)
    for label, group in last.groupby("label", sort=False):
        parts.append(f"{label}: saturated share {group['saturated share'].mean():.2f}, spread "
                     f"{group['action spread'].mean():.3f}, {int(group['constant'].sum())} of {len(group)} "
                     "acting as a constant")
    return ("Final actors (means over runs): " + "; ".join(parts) + ".") if parts else "No diagnosed runs yet."


TRAINING_SHARE: float = 0.1
"""The last share of a run's steps whose training episodes :func:`training_against_test` counts."""


def training_against_test(records: dict[str, list[RunRecord]], share: float = TRAINING_SHARE) -> pd.DataFrame:
    """For each run with a learning record: its training episodes that ended in the last ``share`` of
    its steps (the exploring actor, still learning) beside its final test (the deterministic actor,
    frozen): how many, their success in % and their mean steps. A training success far above the
    test's says the tested actor gets stuck where the exploring, changing one did not."""
    rows = []
    for runs in records.values():
        for record in runs:
            if not record.learning or not record.tests:
                continue
            episodes = pd.DataFrame(record.learning)
            late = episodes[episodes["step"] > (1 - share) * record.config["steps"]]
            test = record.tests[0]
            rows.append({"experiment": record.label, "run": record.run, "training episodes": len(late),
                         "training success": 100 * late["success"].mean() if len(late) else np.nan,
                         "training mean steps": late["length"].mean() if len(late) else np.nan,
                         "test success": 100 * test.success_rate, "test mean steps": test.mean_steps})
    return pd.DataFrame(rows, columns=["experiment", "run", "training episodes", "training success",
                                       "training mean steps", "test success", "test mean steps"])


def training_sentence(table: pd.DataFrame, share: float = TRAINING_SHARE) -> str:
    """Per experiment of a :func:`training_against_test` table: the mean training and test success
    and mean steps over its runs."""
    parts = [f"{label} ({len(group)} run{'s' * (len(group) > 1)}): {group['training success'].mean():.0f} % of the "
             f"training episodes in "
             f"{group['training mean steps'].mean():.0f} mean steps, {group['test success'].mean():.0f} % of the "
             f"test episodes in {group['test mean steps'].mean():.0f}"
             for label, group in table.dropna(subset=["training success"]).groupby("experiment", sort=False)]
    if not parts:
        return "No run has training episodes in its last steps yet."
    return (f"In the last {100 * share:g} % of each run's steps, against its final test: " + "; ".join(parts) + ".")


__all__ = ["CURVE_COLUMNS", "REACH_DIRECT", "REACH_STEPS", "TRAINING_SHARE", "curve_table", "first_reach",
           "reach_curves", "reach_sentences", "saturation_curves", "saturation_sentence", "training_against_test",
           "training_sentence"]
