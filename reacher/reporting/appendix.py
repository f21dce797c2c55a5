"""Thesis Appendix A: every raw score of notebooks 04–06, every reproduced table beside the thesis'.

Reads the records only (:func:`reacher.experiments.load_records`); nothing is trained here (the
corners' constant actions are played on the test episodes to tell a corner run). Each thesis row
gets our n, mean, interval, mean steps, corner runs and direct reach beside the thesis' mean, a
verdict computed from the numbers and the reference levels, and both protocols in words.
"""

from __future__ import annotations

import pandas as pd

from reacher.reporting import thesis
from reacher.experiments import EXPERIMENTS, load_records
from reacher.profiles import Profile
from reacher.reporting.success import (CONSTANT_COLUMN, REFERENCES, best_constant, marked_scores, our_protocol,
                                       reference_levels, reference_scores, score_summary, verdict)

THESIS_ROWS: list[tuple[str, str, str | None, float, str]] = [
    # (section, thesis row, our experiment or None, the thesis' mean in %, the thesis' protocol)
    *[("6.1", row.experiment, name, row.mean, row.protocol) for name, row in zip(
        ["physical_inverse_model", "physical_ddpg", "physical_distributed_ddpg", "physical_async_ddpg",
         "physical_inverse_model_dart"], thesis.PHYSICAL_STATES.itertuples())],
    *[("6.2", row.experiment, f"hybrid_{name}", row.mean, row.protocol) for name, row in zip(
        ["internal_background", "internal_clean", "autoencoder_background", "autoencoder_clean",
         "autoencoder_background_mean", "forward_background", "forward_clean"],
        thesis.hybrid_thesis_table().itertuples())],
    *[("6.3", row.experiment, name, row.mean, row.protocol) for name, row in zip(
        ["pixels_autoencoder"], thesis.pixels_thesis_table().itertuples())],
    *[("6.3", row.experiment, name, row.mean, row.protocol) for name, row in zip(
        ["endtoend_async_ddpg"], thesis.endtoend_thesis_table().itertuples())],
]
"""Every row of the thesis' tables of chapter 6 and the experiment that reproduces it (None: not yet)."""


def comparison_table(profile: Profile, fallback: Profile | None = None) -> pd.DataFrame:
    """One row per thesis row: section, row, the thesis' mean and protocol, ours (n, mean, SD, the
    interval of :func:`reacher.reporting.success.interval`, mean steps, runs at a corner, direct
    reach, protocol) and the verdict against the reference levels and the thesis' mean
    (:func:`reacher.reporting.success.verdict`). A row without records at ``profile`` is read from
    ``fallback``'s records where given (column ``records`` names the profile read)."""
    references = {name: load_records(name, profile) or (load_records(name, fallback) if fallback else [])
                  for name in REFERENCES}
    random, corners, best_steps = reference_levels(
        score_summary(reference_scores({n: r for n, r in references.items() if r})))
    best = best_constant(references)
    columns = ["n", "mean", "SD", "interval", "low", "high", "mean steps", "runs at a corner", CONSTANT_COLUMN,
               "direct reach"]
    rows = []
    for section, label, name, thesis_mean, thesis_protocol in THESIS_ROWS:
        source = profile
        records = load_records(name, profile) if name else []
        if not records and name and fallback is not None:
            source, records = fallback, load_records(name, fallback)
        ours = (score_summary(marked_scores({name: records}, best)).iloc[0][columns].to_dict() if records else
                {"n": 0, **{c: float("nan") for c in columns[1:]}})
        rows.append({"section": section, "experiment": label, "thesis mean": thesis_mean, **ours,
                     "verdict": verdict(ours, random, corners, thesis_mean, best_steps),
                     "records": source.name if records else "",
                     "our protocol": our_protocol(name, source, done=len(records)) if name else "not declared yet",
                     "thesis protocol": thesis_protocol})
    return pd.DataFrame(rows)


def raw_scores(profile: Profile, sections: tuple[str, ...] = ("6.1", "6.2", "6.3")) -> pd.DataFrame:
    """Every test score of every run of the thesis' experiments (and our reference policies), with
    the corner whose constant action it scored (:func:`reacher.reporting.success.marked_scores`)."""
    references = {name: load_records(name, profile) for name in REFERENCES}
    records = {name: load_records(name, profile) for name, declared in EXPERIMENTS.items()
               if declared.thesis_section in sections}
    scores = marked_scores({name: runs for name, runs in records.items() if runs}, best_constant(references))
    scores = scores.assign(section=scores["experiment"].map(lambda name: EXPERIMENTS[name].thesis_section),
                           experiment=scores["label"], **{"success %": 100 * scores["success_rate"]})
    return scores.rename(columns={"test_seed": "test seed", "mean_steps": "mean steps"})[
        ["section", "experiment", "run", "seed", "test", "episodes", "success %", "mean steps", "corner",
         "direct reach"]]
