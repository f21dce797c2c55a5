"""Thesis Appendix A: every raw score of notebooks 04–06, every reproduced table beside the thesis'.

Reads the records only (:func:`reacher.experiments.load_records`); nothing is computed here. Each
thesis row gets our n, mean, 95 % interval and mean steps beside the thesis' mean, a verdict
computed from the numbers, and the budget difference in words.
"""

from __future__ import annotations

import pandas as pd

from reacher import thesis
from reacher.experiments import EXPERIMENTS, load_records, run_specs
from reacher.profiles import Profile
from reacher.reporting import bootstrap_interval

THESIS_ROWS: list[tuple[str, str, str | None, float, str]] = [
    # (section, thesis row, our experiment or None, the thesis' mean in %, the thesis' protocol)
    *[("6.1", row.experiment, name, row.mean, row.protocol) for name, row in zip(
        ["physical_inverse_model", "physical_ddpg", "physical_distributed_ddpg", "physical_async_ddpg",
         "physical_inverse_model_dart"], thesis.PHYSICAL_STATES.itertuples())],
    *[("6.2", f"{experiment}, background {background}", f"hybrid_{name}", sum(raw) / len(raw),
       "2 pretrainings of 100 000 batches × 3 DDPG runs, 100 test episodes")
      for name, ((experiment, background), raw) in zip(
          ["internal_background", "internal_clean", "autoencoder_background", "autoencoder_clean",
           "autoencoder_background_mean", "forward_background", "forward_clean"], thesis.HYBRID_RAW_SCORES.items())],
    ("6.3", "full autoencoder", "pixels_autoencoder", sum(thesis.PIXELS_RAW_SCORES["full autoencoder"]) / 6,
     "2 pretrainings × 3 DDPG runs, 100 test episodes"),
    ("6.3", "end-to-end asynchronous DDPG", "endtoend_async_ddpg", 87.0, "1 run, 500 test episodes"),
]
"""Every row of the thesis' tables of chapter 6 and the experiment that reproduces it (None: not yet)."""


def verdict(n: int, low: float, high: float, thesis_mean: float) -> str:
    """Where the thesis' mean lies against our 95 % interval of the mean."""
    if n == 0:
        return "no runs yet"
    if n == 1:
        return "one run: no interval"
    if low <= thesis_mean <= high:
        return "our interval contains the thesis' mean"
    return "ours above the thesis'" if low > thesis_mean else "ours below the thesis'"


def our_protocol(name: str, profile: Profile) -> str:
    specs = run_specs(name, profile)
    config = specs[0].config
    if "steps" in config:
        workers = f", {config['workers']} workers" if "workers" in config else ""
        return f"{len(specs)} runs × {config['steps']:,} steps{workers}, {config['test_episodes']} test episodes"
    if "batches" in config:
        return (f"{len(specs)} models × {config['tests']} tests × {config['test_episodes']} episodes, "
                f"{config['batches']:,} batches")
    return f"{config['tests']} tests × {config['test_episodes']} episodes"


def comparison_table(profile: Profile) -> pd.DataFrame:
    """One row per thesis row: section, row, the thesis' mean and protocol, ours (n, mean, SD,
    95 % interval, mean steps, protocol) and the verdict."""
    rows = []
    for section, label, name, thesis_mean, thesis_protocol in THESIS_ROWS:
        tests = [test for record in (load_records(name, profile) if name else []) for test in record["tests"]]
        success = pd.Series([100 * t["success_rate"] for t in tests], dtype=float)
        low, high = bootstrap_interval(success.to_numpy()) if len(success) else (float("nan"), float("nan"))
        rows.append({"section": section, "experiment": label, "thesis mean": thesis_mean, "n": len(success),
                     "mean": success.mean() if len(success) else float("nan"),
                     "SD": success.std(ddof=1) if len(success) > 1 else float("nan"),
                     "CI95 low": low, "CI95 high": high,
                     "mean steps": pd.Series([t["mean_steps"] for t in tests], dtype=float).mean(),
                     "verdict": verdict(len(success), low, high, thesis_mean),
                     "our protocol": our_protocol(name, profile) if name else "not declared yet",
                     "thesis protocol": thesis_protocol})
    return pd.DataFrame(rows)


def raw_scores(profile: Profile, sections: tuple[str, ...] = ("6.1", "6.2", "6.3")) -> pd.DataFrame:
    """Every test score of every run of the thesis' experiments (and our reference policies)."""
    rows = []
    for name, declared in EXPERIMENTS.items():
        if declared.thesis_section not in sections:
            continue
        for record in load_records(name, profile):
            for test in record["tests"]:
                rows.append({"section": declared.thesis_section, "experiment": declared.label, "run": record["run"],
                             "seed": record["seed"], "test": test["test"], "episodes": test["episodes"],
                             "success %": 100 * test["success_rate"], "mean steps": test["mean_steps"]})
    return pd.DataFrame(rows, columns=["section", "experiment", "run", "seed", "test", "episodes", "success %",
                                       "mean steps"])
