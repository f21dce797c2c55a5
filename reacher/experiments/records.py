"""Reading finished runs back: an experiment's records, their scores and learning curves."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from reacher.experiments.catalogue import Experiment
from reacher.experiments.runs import run_specs
from reacher.profiles import Profile, as_profile


def read_record(path: Path) -> dict:
    """The record at ``path``; ``ValueError`` naming the file where it is not a whole record (a
    copy cut short, an edit), and what to do about it."""
    try:
        record = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{path} is not a whole record ({error}); delete it, or run its experiment with --force, "
                         "to compute the run again") from None
    if not isinstance(record, dict) or "tests" not in record:
        raise ValueError(f"{path} is not a run's record (no tests); delete it, or run its experiment with --force")
    return record


def load_records(name: str | Experiment, profile: str | Profile = "quick", device: str = "cpu") -> list[dict]:
    """The finished runs of experiment ``name`` under ``profile`` (only those of its current
    protocol), in run order. Raises ``ValueError`` naming a damaged record (:func:`read_record`)."""
    profile = as_profile(profile)
    return [read_record(spec.path()) for spec in run_specs(name, profile, device) if spec.path().exists()]


def scores_table(records: dict[str, list[dict]]) -> pd.DataFrame:
    """One row per test of every run: experiment, label, run, seed, test, test_seed, episodes,
    success_rate, mean_steps, mean_return."""
    rows = [{"experiment": name, "label": record["label"], "run": record["run"], "seed": record["seed"], **test}
            for name, runs in records.items() for record in runs for test in record["tests"]]
    return pd.DataFrame(rows, columns=["experiment", "label", "run", "seed", "test", "test_seed", "episodes",
                                       "success_rate", "mean_steps", "mean_return"])


def learning_records(records: list[dict]) -> list[pd.DataFrame]:
    """The learning record of each run (one row per training episode)."""
    return [pd.DataFrame(record["learning"]) for record in records if record.get("learning")]


def trained_state_model(name: str | Experiment, profile: str | Profile = "quick", run: int = 0,
                        device: str = "cpu") -> Any:
    """The state model (a torch module in eval mode, on the CPU) that run ``run`` of the pretraining
    experiment ``name`` wrote beside its record; ``device``: the one its run was asked for (part of its key)."""
    from reacher.representations import load_state_model

    profile = as_profile(profile)
    return load_state_model(run_specs(name, profile, device)[run].model_path())
