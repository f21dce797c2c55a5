"""Time to reach (notebook 03): what ``bench/bench_time_to_reach.py`` measured, as a table and a figure.

Each row of the benchmark is one (learner, seed): its training seconds and environment steps until
its deterministic policy first passed the check (direct reach and mean steps on a fixed test set),
or, where it did not within its cap, its best check.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

LEARNER_LABELS: dict[str, str] = {
    "ddpg": "DDPG baseline", "distributed_ddpg": "distributed DDPG (listing)",
    "async_ddpg": "asynchronous DDPG (listing)", "distributed_ddpg_replay": "distributed DDPG with replay",
    "async_ddpg_replay": "asynchronous DDPG with replay", "sb3_td3": "TD3 (Stable-Baselines3)",
    "sb3_sac": "SAC (Stable-Baselines3)", "vectorised_ddpg": "vectorised DDPG (32 arms, one learner)",
}


def load_time_to_reach(path: Path) -> dict | None:
    """The benchmark's file (machine, criterion, rows), or None where it has not been run."""
    return json.loads(Path(path).read_text()) if Path(path).exists() else None


def time_to_reach_table(benchmark: dict, baseline: str = "ddpg") -> pd.DataFrame:
    """One row per learner: seeds that reached out of those run, the median and range of their
    seconds and steps, the median's ratio to ``baseline``'s (where it reached), and the best check
    of the seeds that did not."""
    frame = pd.DataFrame(benchmark["rows"])
    rows = []
    for learner, runs in frame.groupby("learner", sort=False):
        reached = runs[runs["reached"]]
        seconds, steps = reached["seconds"].to_numpy(float), reached["steps"].to_numpy(float)
        best = [r["best"] for r in runs[~runs["reached"]].to_dict("records")]
        rows.append({
            "learner": LEARNER_LABELS.get(learner, learner), "key": learner,
            "reached": f"{len(reached)} of {len(runs)}",
            "median seconds": float(np.median(seconds)) if len(seconds) else None,
            "seconds (range)": f"{seconds.min():.0f}–{seconds.max():.0f}" if len(seconds) else "",
            "median steps": float(np.median(steps)) if len(steps) else None,
            "cap (s)": float(runs["cap_seconds"].max()),
            "best of the others (success, mean steps, direct reach)": "; ".join(
                f"{b['success_rate']:.2f}, {b['mean_steps']:.0f}, {b['direct_reach'] or 0:.2f} at "
                + f"{b['steps']:,}".replace(",", " ") for b in best)})
    table = pd.DataFrame(rows)
    medians = table.set_index("key")["median seconds"]
    reference = medians.get(baseline)
    table[f"× faster than {LEARNER_LABELS.get(baseline, baseline)}"] = (
        [reference / m if (m and reference) else None for m in table["median seconds"]])
    return table.drop(columns="key")


def time_to_reach_summary(benchmark: dict, reach: pd.DataFrame) -> str:
    """Notebook 03's words on a :func:`time_to_reach_table` (``reach``) of ``benchmark``: the machine
    and criterion, each learner that reached (fastest first) with its median and range, each that
    did not with its cap and best checks, and how many times shorter the vectorised learner's median
    is than each other's (medians of the seeds that reached)."""
    machine, criterion = benchmark["machine"], benchmark["criterion"]
    lines = [f"Measured on {machine['platform']} ({machine['cpu_count']} cores, torch {machine['torch']}), one core "
             f"each; criterion: direct reach ≥ {criterion['direct_reach']:.0%} and mean steps ≤ "
             f"{criterion['mean_steps']:.0f} on {criterion['test_episodes']} test episodes."]
    for _, row in reach.dropna(subset=["median seconds"]).sort_values("median seconds").iterrows():
        steps = f"{row['median steps']:,.0f}".replace(",", " ")
        lines.append(f"- {row['learner']}: {row['reached']} seeds reached, median {row['median seconds']:.0f} CPU s "
                     f"({row['seconds (range)']} s), {steps} steps")
    for _, row in reach[reach["median seconds"].isna()].iterrows():
        lines.append(f"- {row['learner']}: no seed reached within {row['cap (s)']:.0f} CPU s; best (success, "
                     f"mean steps, direct reach): {row['best of the others (success, mean steps, direct reach)']}")
    medians = reach.set_index("learner")["median seconds"].dropna()
    vectorised = LEARNER_LABELS["vectorised_ddpg"]
    if vectorised in medians and len(medians) > 1:
        lines.append("The vectorised learner's median is " + ", ".join(
            f"{medians[other] / medians[vectorised]:.1f}× shorter than {other}'s"
            for other in medians.index if other != vectorised) + " (medians of the seeds that reached).")
    return "\n".join(lines)


def time_to_reach_figure(benchmark: dict) -> plt.Figure:
    """Each seed's training seconds to reach (dots), or its cap where it did not (open markers)."""
    frame = pd.DataFrame(benchmark["rows"])
    learners = list(dict.fromkeys(frame["learner"]))
    fig, ax = plt.subplots(figsize=(7.5, 0.5 * len(learners) + 1.6))
    for y, learner in enumerate(learners):
        runs = frame[frame["learner"] == learner]
        hit = runs[runs["reached"]]
        ax.scatter(hit["seconds"], [y] * len(hit), color="C0", zorder=3, label="reached" if y == 0 else None)
        missed = runs[~runs["reached"]]
        ax.scatter(missed["cap_seconds"], [y] * len(missed), facecolors="none", edgecolors="C3", zorder=3,
                   label="not within its cap" if len(missed) else None)
    ax.set_yticks(range(len(learners)), [LEARNER_LABELS.get(name, name) for name in learners])
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_ylim(-0.6, len(learners) - 0.4)
    ax.set_xlabel("training CPU seconds on one core (log scale)")
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), loc="upper center", bbox_to_anchor=(0.5, -0.35), ncol=2, fontsize=8)
    criterion = benchmark.get("criterion", {})
    ax.set_title(f"Time to reach: direct reach ≥ {criterion.get('direct_reach', 0.7):.0%} and mean steps ≤ "
                 f"{criterion.get('mean_steps', 150):.0f}, one seed a dot\n({benchmark['machine']['cpu_count']} cores, "
                 f"torch {benchmark['machine']['torch']}; profile quick's benchmark)", fontsize=9)
    fig.tight_layout()
    return fig


def scaling_figure(benchmark: dict, baseline_rows: dict | None = None) -> plt.Figure:
    """The vectorised learner's CPU seconds to reach against the number of arms and against the batch
    (one seed each; a run that did not reach within its cap drawn open at the cap). ``baseline_rows``,
    the main benchmark, adds its default configuration (32 arms, batch 256)."""
    from reacher.profiles import VECTOR_LEARNER

    rows = [row for row in benchmark["rows"] if row["learner"] == "vectorised_ddpg"]
    defaults = [row for row in (baseline_rows or {}).get("rows", []) if row["learner"] == "vectorised_ddpg"]
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2), sharey=True)
    for ax, name, label in zip(axes, ("num_envs", "batch_size"), ("arms stepped as one batch", "batch size")):
        points = [(row["changes"][name], row) for row in rows if name in row.get("changes", {})]
        points += [(VECTOR_LEARNER[name], row) for row in defaults]
        for value, row in sorted(points, key=lambda p: p[0]):
            if row["reached"]:
                ax.scatter(value, row["seconds"], color="C0", zorder=3)
            else:
                ax.scatter(value, row["cap_seconds"], facecolors="none", edgecolors="C3", zorder=3)
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.axvline(VECTOR_LEARNER[name], color="grey", lw=0.8, ls=":")
    axes[0].set_ylabel("training CPU seconds to reach")
    fig.suptitle("Vectorised DDPG: time to reach by arms and batch (filled: reached; open: not within the cap; "
                 "dotted: the default)", fontsize=8)
    fig.tight_layout()
    return fig
