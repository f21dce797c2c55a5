"""Thesis Appendix A: every raw score of notebooks 04–06, every reproduced table beside the thesis'.

Reads the records only (:func:`reacher.experiments.load_records`); nothing is computed here. Each
thesis row gets our n, mean, 95 % interval and mean steps beside the thesis' mean, a verdict
computed from the numbers, and the budget difference in words.
"""

from __future__ import annotations

import pandas as pd

from reacher.reporting import thesis
from reacher.experiments import EXPERIMENTS, load_records, run_specs
from reacher.profiles import Profile
from reacher.reporting.tables import bootstrap_interval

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


def our_protocol(name: str, profile: Profile, device: str = "cpu") -> str:
    """Experiment ``name``'s protocol under ``profile`` in words: runs, steps, workers and their
    schedule, tests; an inverse model's data and batches."""
    specs = run_specs(name, profile, device)
    c, runs = specs[0].config, len(specs)
    if "steps" in c:
        workers = ""
        if "workers" in c:
            workers = f", {c['workers']} workers ({c['hyperparameters'].get('schedule', 'processes')})"
        return f"{runs} runs × {c['steps']:,} steps{workers}, {c['test_episodes']} test episodes"
    if "batches" in c:
        return (f"{runs} model{'s' * (runs > 1)} × {c['tests']} tests × {c['test_episodes']} episodes; "
                f"{c['data_episodes']} random episodes, {c['batches']:,} batches of {c['batch_size']}")
    return f"{c['tests']} tests × {c['test_episodes']} episodes"


def comparison_table(profile: Profile, fallback: Profile | None = None) -> pd.DataFrame:
    """One row per thesis row: section, row, the thesis' mean and protocol, ours (n, mean, SD,
    95 % interval, mean steps, protocol) and the verdict. A row without records at ``profile`` is
    read from ``fallback``'s records where given (column ``records`` names the profile read)."""
    rows = []
    for section, label, name, thesis_mean, thesis_protocol in THESIS_ROWS:
        source = profile
        records = load_records(name, profile) if name else []
        if not records and name and fallback is not None:
            source, records = fallback, load_records(name, fallback)
        tests = [test for record in records for test in record["tests"]]
        success = pd.Series([100 * t["success_rate"] for t in tests], dtype=float)
        low, high = bootstrap_interval(success.to_numpy()) if len(success) else (float("nan"), float("nan"))
        rows.append({"section": section, "experiment": label, "thesis mean": thesis_mean, "n": len(success),
                     "mean": success.mean() if len(success) else float("nan"),
                     "SD": success.std(ddof=1) if len(success) > 1 else float("nan"),
                     "CI95 low": low, "CI95 high": high,
                     "mean steps": pd.Series([t["mean_steps"] for t in tests], dtype=float).mean(),
                     "verdict": verdict(len(success), low, high, thesis_mean),
                     "records": source.name if records else "",
                     "our protocol": our_protocol(name, source) if name else "not declared yet",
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
