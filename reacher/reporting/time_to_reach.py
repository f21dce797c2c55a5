"""Time to reach (notebook 03): what ``bench/bench_time_to_reach.py`` measured, as a table and a figure.

Each row of the benchmark is one (learner, seed): its training seconds and environment steps until
its deterministic policy first passed the check (direct reach and mean steps on a fixed test set),
or, where it did not within its cap, its best check.
"""

from __future__ import annotations

import json
from pathlib import Path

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


def time_to_reach_figure(benchmark: dict) -> plt.Figure:
    """Each seed's training seconds to reach (dots), or its cap where it did not (open markers)."""
    frame = pd.DataFrame(benchmark["rows"])
    learners = list(dict.fromkeys(frame["learner"]))
    fig, ax = plt.subplots(figsize=(6.5, 0.45 * len(learners) + 1.2))
    for y, learner in enumerate(learners):
        runs = frame[frame["learner"] == learner]
        hit = runs[runs["reached"]]
        ax.scatter(hit["seconds"], [y] * len(hit), color="C0", zorder=3, label="reached" if y == 0 else None)
        missed = runs[~runs["reached"]]
        ax.scatter(missed["cap_seconds"], [y] * len(missed), facecolors="none", edgecolors="C3", zorder=3,
                   label="not within its cap" if len(missed) else None)
    ax.set_yticks(range(len(learners)), [LEARNER_LABELS.get(name, name) for name in learners])
    ax.set_xscale("log")
    ax.set_xlabel("training CPU seconds (one core) until direct reach ≥ 70 % and mean steps ≤ 150")
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), loc="lower right", fontsize=8)
    ax.set_title(f"Time to reach ({benchmark['machine']['platform'].split('-')[0]}, one core each)")
    fig.tight_layout()
    return fig
