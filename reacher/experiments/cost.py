"""What a profile's runs cost, estimated from the wall times of another profile's records."""

from __future__ import annotations

import numpy as np
import pandas as pd

from reacher.experiments.catalogue import EXPERIMENTS, PLANAR
from reacher.experiments.methods import method_of
from reacher.experiments.records import load_records
from reacher.experiments.runs import run_specs
from reacher.profiles import Profile, as_profile


SECTION_NOTEBOOKS: dict[str, str] = {"5.3": "03", "5.3, external check": "03", "6.1": "04", "6.1, ablation": "04",
                                     "6.1, schedules": "04", "6.1, beyond the thesis": "04",
                                     "6.2, pretraining": "05", "6.2": "05", "6.2, beyond the thesis": "05",
                                     "6.2, budget ladder": "05",
                                     "6.3, pretraining": "06", "6.3": "06", "6.3, beyond the thesis": "06",
                                     "6.3, ablation": "06"}
"""The notebook that shows each thesis section's experiments."""


def protocol_cost(measured: str | Profile = "quick", target: str | Profile = "full",
                  names: list[str] | None = None) -> pd.DataFrame:
    """What ``target``'s runs would cost in core-hours, from the wall times that ``measured``'s
    records hold: core-seconds per unit of each run's method (its ``unit``: an environment step of a
    learner, a batch of a pretraining or an inverse model, else a run), times ``target``'s steps or
    batches; what a run spends besides (its tests, a memory's generation) scales with its test
    episodes. A parallel variant is charged every core of the machine it ran on (its workers filled
    them) in the process schedule, one in the lockstep schedule; any other run one core. Notebook
    03's single runs are charged at the rate of the same variant's 6.1 runs (the same code on the
    same arm), and a lockstep run of ``target`` at the rate of the same variant's lockstep runs
    on the planar reacher where ``measured`` has only worker processes of it (on pixels, at the
    process schedule's rate: an upper bound). A resumed run's training time is the sum over its
    attempts, and its tests cost what the others' did (0 where every run was resumed; column
    ``measured on`` says so). An experiment with no such record has no estimate (NaN)."""
    measured = as_profile(measured)
    target = as_profile(target)
    rows = []
    for name, declared in EXPERIMENTS.items():
        if names is not None and name not in names:
            continue
        source = name.replace("training_", "physical_", 1) if declared.budget == "training" else name
        specs, note = run_specs(name, target), ""
        if specs[0].lockstep and not run_specs(source, measured)[0].lockstep:
            # a lockstep run costs what the same variant's lockstep runs on the same arm cost
            lockstep_source = f"physical_{declared.method}_lockstep"
            if declared.env_id == PLANAR and lockstep_source in EXPERIMENTS:
                source = lockstep_source
            else:
                note = ", process schedule: an upper bound for lockstep"
        records = load_records(source, measured)
        method = method_of(declared.method)
        unit, field = method.unit, method.unit_field  # e.g. "step" counted by the protocol's "steps"
        config = specs[0].config
        target_units = config[field] if field else 1
        target_episodes = config.get("tests", 0) * config.get("test_episodes", 0)
        per_unit = other = np.nan
        if records:
            # worker processes filled every core of their machine; a lockstep run took one
            cores = np.array([r.machine["cpu_count"] if r.config.get("workers") and
                              r.config["hyperparameters"].get("schedule") != "lockstep" else 1 for r in records])
            wall = np.array([r.wall_time for r in records])
            training = np.array([r.training_wall_time or (r.wall_time if field else 0.0) for r in records])
            # a resumed run's training time adds up over its attempts, its wall time is the last attempt's:
            # its time besides training (the tests) is not known, and the others' stand for it
            besides = np.where(training <= wall, wall - training, np.nan)
            units = np.array([r.config[field] if field else 1 for r in records])
            episodes = np.array([sum(t.episodes for t in r.tests) for r in records])
            per_unit = float(np.mean(cores * training / units))
            scale = target_episodes / episodes if episodes.all() else np.ones(len(records))
            other = float(np.nanmean(cores * besides * scale)) if np.isfinite(besides).any() else 0.0
            if np.isnan(besides).any():
                note += f", {int(np.isnan(besides).sum())} resumed: tests not timed"
        rows.append({"notebook": SECTION_NOTEBOOKS[declared.thesis_section], "experiment": name,
                     "measured on": f"{source} ({len(records)} runs{note})" if records else "not measured",
                     "runs": len(specs), "unit": unit, "units per run": target_units,
                     "core-s per unit": per_unit, "core-s per run besides": other,
                     "core-hours": len(specs) * (per_unit * target_units + other) / 3600})
    return pd.DataFrame(rows)
