"""Tables as files: CSV, Markdown and LaTeX under ``results/<profile>/tables/``, written atomically."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from reacher import paths
from reacher.experiments.records import RunRecord
from reacher.experiments.sections import Section
from reacher.reporting import thesis
from reacher.paths import write_atomic


def machine_name() -> str:
    """The machine a measurement ran on, as the measured tables name it."""
    import os
    import platform

    import torch

    return (f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, {platform.system()}, "
            f"torch {torch.__version__}")


def measured_table(name: str, profile: str, measure: Callable[[], pd.DataFrame], remeasure: bool = False,
                   float_format: str = "{:.4g}") -> pd.DataFrame:
    """A machine-dependent table (a throughput, a speed, a timing): the committed one of ``profile``
    as it is, so that a plain ``reproduce`` from unchanged records rewrites nothing; measured now
    where ``remeasure`` is set or no table is committed, saved with the machine it ran on (column
    ``measured on``)."""
    csv = paths.results_dir(profile) / "tables" / f"{name}.csv"
    if csv.exists() and not remeasure:
        table = pd.read_csv(csv)
        if "measured on" not in table:  # committed before the tables named their machine
            table["measured on"] = "a machine not recorded"
        return table
    table = measure()
    table["measured on"] = machine_name()
    save_table(table, name, profile, float_format)
    return table


def save_table(table: pd.DataFrame, name: str, profile: str | Section, float_format: str = "{:.4g}") -> Path | None:
    """Write ``name``.csv, .md and .tex for ``profile`` and return the CSV path; for a notebook
    section (:class:`~reacher.experiments.Section`), at its notebook's profile, and only where it
    shows that profile's records (else nothing is written: None)."""
    if isinstance(profile, Section):
        if not profile.saves:
            return None
        profile = profile.asked.name
    folder = paths.results_dir(profile) / "tables"
    csv = folder / f"{name}.csv"
    write_atomic(csv, table.to_csv(index=False))
    write_atomic(csv.with_suffix(".md"), table.to_markdown(index=False, floatfmt=".4g") + "\n")
    write_atomic(csv.with_suffix(".tex"), table.to_latex(index=False, float_format=float_format.format))
    print(f"saved table: {paths.shown(csv)}")
    return csv


def hyperparameter_table() -> pd.DataFrame:
    """tab:hyperparameters, generated from :class:`reacher.profiles.Hyperparameters` itself: the
    thesis' rows first, then the settings it left to keras-rl or to us."""
    import dataclasses

    from reacher.profiles import HYPERPARAMETER_SOURCES, THESIS_HYPERPARAMETERS, Hyperparameters

    hp = Hyperparameters()
    rows = [(THESIS_HYPERPARAMETERS.get(f.name, f.name.replace("_", " ")), str(getattr(hp, f.name)),
             HYPERPARAMETER_SOURCES[f.name]) for f in dataclasses.fields(hp)]
    rows.sort(key=lambda row: row[2] != "thesis (tab:hyperparameters)")
    return pd.DataFrame(rows, columns=["parameter", "value", "source"])


def bootstrap_interval(values: np.ndarray | list[float], confidence: float = 0.95, resamples: int = 10_000,
                       seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``values`` (both ends equal the value for n = 1)."""
    values = np.asarray(values, dtype=np.float64)
    if len(values) == 0:
        return float("nan"), float("nan")
    means = np.random.default_rng(seed).choice(values, size=(resamples, len(values))).mean(axis=1)
    low, high = np.quantile(means, [(1 - confidence) / 2, (1 + confidence) / 2])
    return float(low), float(high)


def diagnosed_runs(records: dict[str, list[RunRecord]]) -> pd.DataFrame:
    """One row per DDPG run with its test score and the diagnostics of its actor and critic early
    in training and at its end (:func:`reacher.learning.algorithms.diagnostics.policy_diagnostics`)."""
    rows = []
    for name, runs in records.items():
        for record in runs:
            early, final = record.diagnostics["early"], record.diagnostics["final"]
            test = record.tests[0]
            rows.append({"experiment": name, "variant": record.config["method"], "cell": record.label,
                         "seed": record.seed, "success_rate": test.success_rate, "mean_steps": test.mean_steps,
                         "early step": early["step"], "early agreement": early["sign_agreement"],
                         "early at corner": early["at_corner"], "agreement": final["sign_agreement"],
                         "at corner": final["at_corner"], "corner share": final["corner_share"],
                         "mean |pre-activation|": final["mean_abs_preactivation"]})
    return pd.DataFrame(rows)


def ablation_summary(runs: pd.DataFrame) -> pd.DataFrame:
    """Per variant and cell of :func:`diagnosed_runs`: n, success in % (mean, SD), mean steps
    (mean, SD), how many runs end at a corner of the action square, and the critic's sign
    agreement with ∂r/∂a early and at the end (means)."""
    grouped = runs.groupby(["variant", "cell"], sort=False)
    return pd.DataFrame({
        "n": grouped.size(),
        "success %": 100 * grouped["success_rate"].mean(), "success SD": 100 * grouped["success_rate"].std(ddof=1),
        "mean steps": grouped["mean_steps"].mean(), "steps SD": grouped["mean_steps"].std(ddof=1),
        "at a corner early":
            grouped["early at corner"].sum().astype(int).astype(str) + "/" + grouped.size().astype(str),
        "at a corner at the end":
            grouped["at corner"].sum().astype(int).astype(str) + "/" + grouped.size().astype(str),
        "agreement early": grouped["early agreement"].mean(), "agreement at the end": grouped["agreement"].mean(),
    }).reset_index()


def pretraining_table(records: dict[str, list[RunRecord]]) -> pd.DataFrame:
    """One row per pretraining run: its model, held-out errors (angles in degrees on the circle,
    the target as a share of the arm's reach, the autoencoder's reconstruction MSE), last losses,
    batches per second and training time."""
    rows = []
    for _name, runs in records.items():
        for record in runs:
            errors = record.extra["errors"]
            losses = {f"final {k} loss": v[-1] for k, v in record.extra["losses"].items() if k != "batch"}
            rows.append({"model": record.label, "run": record.run, "kind": record.config["kind"],
                         "batches": record.config["batches"], "shoulder error °": errors["shoulder_error_deg"],
                         "elbow error °": errors["elbow_error_deg"],
                         "target error (reach)": errors["target_error_reach"],
                         "reconstruction MSE": errors.get("reconstruction_mse", float("nan")), **losses,
                         "batches/s": record.extra["batches_per_second"],
                         "training min": record.training_wall_time / 60})
    return pd.DataFrame(rows)


PIXEL_ERRORS: dict[str, str] = {
    "reconstruction_mse": "reconstruction MSE", "mean_frame_mse": "mean frame's MSE", "kl": "KL per frame",
    "active_units": "active code units", "action_mse": "action MSE", "no_action_mse": "no action's MSE",
    "next_code_mse": "next code MSE", "unchanged_code_mse": "unchanged code's MSE",
    "probe_shoulder_error_deg": "probe: shoulder error °", "probe_elbow_error_deg": "probe: elbow error °",
    "probe_target_error_reach": "probe: target error (reach)",
}
"""The held-out errors of a pixel-only model (:func:`reacher.representations.pretraining.pixel_heldout_errors`)
as table columns, each error beside its learnt-nothing yardstick."""


def pixel_pretraining_table(records: dict[str, list[RunRecord]]) -> pd.DataFrame:
    """One row per pretraining run of a pixel-only model: its held-out errors (:data:`PIXEL_ERRORS`;
    empty where the model has no such error), last losses, batches per second and training time."""
    rows = []
    for runs in records.values():
        for record in runs:
            errors = record.extra["errors"]
            losses = {f"final {k} loss": v[-1] for k, v in record.extra["losses"].items() if k != "batch"}
            rows.append({"model": record.label, "run": record.run, "memory": record.extra["memory"],
                         "batches": record.config["batches"],
                         **{column: errors.get(key, float("nan")) for key, column in PIXEL_ERRORS.items()}, **losses,
                         "batches/s": record.extra["batches_per_second"],
                         "training min": record.training_wall_time / 60})
    return pd.DataFrame(rows)


def corner_of_each_run(records: list[RunRecord],
                       env_id: str = "reacher/PlanarReacher-v0") -> list[tuple[float, float] | None]:
    """For each run, the corner of the action square whose constant action scored exactly what
    its actor scored on its first test's episodes (:func:`reacher.learning.evaluation.matching_corner`), or
    None: the score-based detector, which works for any actor, pixels included."""
    from reacher.learning.evaluation import matching_corner

    return [matching_corner(record.tests[0].to_dict(), env_id) for record in records]


EXACT_SPLITS: int = 200_000
"""Up to this many splits a permutation test enumerates them all; beyond (15 runs against 15:
1.6e8) it draws this many at random."""


def permutation_p_value(a: np.ndarray | list[float], b: np.ndarray | list[float], seed: int = 0) -> float:
    """Two-sided permutation test of the difference of two means: the share of the splits of the
    pooled values into groups of len(a) and len(b) whose difference is at least as large; exact
    (every split) up to :data:`EXACT_SPLITS` splits, else over that many random ones."""
    from itertools import combinations
    from math import comb

    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    pooled, observed = np.concatenate([a, b]), abs(a.mean() - b.mean())
    if comb(len(pooled), len(a)) > EXACT_SPLITS:
        rng = np.random.default_rng(seed)
        splits = np.argsort(rng.random((EXACT_SPLITS, len(pooled))), axis=1)
        first = pooled[splits[:, :len(a)]].mean(axis=1)
        second = pooled[splits[:, len(a):]].mean(axis=1)
        return float(np.mean(np.abs(first - second) >= observed - 1e-12))
    total, extreme = 0, 0
    for chosen in combinations(range(len(pooled)), len(a)):
        mask = np.zeros(len(pooled), bool)
        mask[list(chosen)] = True
        total += 1
        extreme += abs(pooled[mask].mean() - pooled[~mask].mean()) >= observed - 1e-12
    return extreme / total


def detectable_difference(a: np.ndarray | list[float], b: np.ndarray | list[float], power: float = 0.8) -> float:
    """The smallest true difference of means that a two-sided test at the 5 % level finds with
    ``power`` (0.8 or 0.9), given the groups' sizes and their pooled SD (normal approximation:
    (z₀.₉₇₅ + z_power) · SD · √(1/n₁ + 1/n₂))."""
    z = {0.8: 0.8416, 0.9: 1.2816}[power]
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    pooled = np.sqrt(((len(a) - 1) * a.var(ddof=1) + (len(b) - 1) * b.var(ddof=1)) / (len(a) + len(b) - 2))
    return float((1.95996 + z) * pooled * np.sqrt(1 / len(a) + 1 / len(b)))


def schedule_comparison(records: dict[tuple[str, str], list[RunRecord]]) -> pd.DataFrame:
    """The same variant's runs in two schedules side by side: ``records`` maps (variant label,
    schedule) to its runs, two schedules per variant, the first taken as the reference. Per row:
    n, success in % (mean, 95 % bootstrap interval), mean steps (mean, interval), the runs whose
    actor ends at a corner; per variant (on the second schedule's row): the difference of the means
    from the first schedule's, an exact permutation test's p, and the difference each measure
    would need to be found with 80 % power at these n."""
    rows, reference = [], {}
    for (variant, schedule), runs in records.items():
        success = np.array([100 * r.tests[0].success_rate for r in runs])
        steps = np.array([r.tests[0].mean_steps for r in runs])
        corners = corner_of_each_run(runs)
        low, high = bootstrap_interval(success)
        steps_low, steps_high = bootstrap_interval(steps)
        row = {"variant": variant, "schedule": schedule, "n": len(runs), "success %": success.mean(),
               "success CI95 low": low, "success CI95 high": high, "mean steps": steps.mean(),
               "steps CI95 low": steps_low, "steps CI95 high": steps_high,
               "runs at a corner": f"{sum(c is not None for c in corners)}/{len(runs)}"}
        if variant in reference and len(runs) > 1 and len(reference[variant][0]) > 1:
            ref_success, ref_steps = reference[variant]
            row.update({"success difference": success.mean() - ref_success.mean(),
                        "success p": permutation_p_value(success, ref_success),
                        "success detectable": detectable_difference(success, ref_success),
                        "steps difference": steps.mean() - ref_steps.mean(),
                        "steps p": permutation_p_value(steps, ref_steps),
                        "steps detectable": detectable_difference(steps, ref_steps)})
        reference.setdefault(variant, (success, steps))
        rows.append(row)
    return pd.DataFrame(rows)


def wall_time_table(records: dict[str, list[RunRecord]], labels: dict[str, str], side_by_side: int) -> pd.DataFrame:
    """tab:wallTimePhysicalStates from the runs' records: per experiment (``labels``: name → row) its
    workers, schedule and cores used (a lockstep run one, worker processes at most
    ``side_by_side``, the runs that shared the machine), the mean training wall time per run and its
    SD, steps/s, the speed-up over the DDPG baseline's row and the thesis' claim."""
    rows = []
    for name, label in labels.items():
        runs = records.get(name) or []
        if not runs:
            continue
        times = pd.Series([r.training_wall_time for r in runs])
        config = runs[0].config
        workers = config.get("workers", 1)
        lockstep = config["hyperparameters"].get("schedule") == "lockstep"
        rows.append({"experiment": label, "workers": workers,
                     "schedule": config["hyperparameters"].get("schedule", "processes") if "workers" in config else "",
                     "cores used": 1 if lockstep else min(workers, side_by_side),
                     "runs": len(runs), "steps": config["steps"], "wall time per run (s)": times.mean(),
                     "SD (s)": times.std(ddof=1) if len(times) > 1 else float("nan"),
                     "steps/s": config["steps"] / times.mean()})
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    baseline = table.loc[table["experiment"] == "DDPG baseline", "wall time per run (s)"]
    table["speed-up over the baseline"] = (baseline.iloc[0] / table["wall time per run (s)"] if len(baseline)
                                           else float("nan"))
    table["thesis speed-up"] = table["experiment"].map({"asynchronous DDPG": f"> {thesis.ASYNC_SPEEDUP:g}"}).fillna("")
    return table


def vae_convergence(pretraining: pd.DataFrame, vae_records: list[RunRecord], vae: str, autoencoder: str, latent: int,
                    batches: int) -> str:
    """Notebook 06's answer, in numbers, to whether the VAE converged: its held-out reconstruction
    error against the mean frame's, its active code units and KL per frame, and the batch at which
    its KL term first fell below 0.01 nats (posterior collapse), beside the full autoencoder's
    summed error. ``pretraining``: :func:`pixel_pretraining_table`'s rows; ``vae``, ``autoencoder``:
    their labels there."""
    rows = pretraining[pretraining["model"] == vae]
    full = pretraining[pretraining["model"] == autoencoder]
    reconstruction, mean_frame = rows["reconstruction MSE"].to_numpy(), rows["mean frame's MSE"].to_numpy()
    pixels = 64 * 64  # the grey planar frame: the VAE's reconstruction term is the summed squared error
    losses = [pd.DataFrame(r.extra["losses"]) for r in vae_records]
    collapsed_at = [int(loss.loc[loss["kl"] < 0.01, "batch"].min()) if (loss["kl"] < 0.01).any() else None
                    for loss in losses]
    return (
        f"**Does the VAE converge?** In {(reconstruction < 0.99 * mean_frame).sum()} of {len(rows)} pretrainings "
        "its held-out reconstruction error is more than 1 % below the mean frame's ("
        + ", ".join(f"{a:.5f} against {b:.5f}: {100 * a / b:.1f} %" for a, b in zip(reconstruction, mean_frame)) + "); "
        f"code units that carry information (mean KL above 0.01 nats): "
        f"{', '.join(str(int(u)) for u in rows['active code units'])} of {latent}; KL per frame "
        f"{', '.join(f'{k:.2g}' for k in rows['KL per frame'])} nats. A VAE whose KL term pulls every unit to the "
        "prior (no active unit) has collapsed: its decoder draws the mean frame whatever the input, and its code "
        "tells the DDPG nothing. Why, in numbers: the code was worth having — the full autoencoder's code cuts the "
        f"summed squared error per frame from {pixels * mean_frame.mean():.1f} (the mean frame) to "
        f"{pixels * full['reconstruction MSE'].mean():.1f} — "
        f"but the KL term drove every unit to the prior early (its mean over a logging interval first fell below 0.01 "
        f"nats per frame at batch {', '.join(str(b) for b in collapsed_at)} of {batches:,}), before the encoder "
        "carried anything, and a decoder that has learnt "
        "to ignore its input (then pure noise) gives the encoder almost no gradient to leave it (posterior collapse). "
        "KL annealing or free bits are the usual remedies; they are beyond the thesis' VAE and not tried here.")
