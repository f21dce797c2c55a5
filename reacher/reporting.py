"""Tables as files: CSV, Markdown and LaTeX under ``results/<profile>/tables/``, written atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from reacher import paths


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write ``text`` (or bytes) to ``path`` through a temporary file and a rename, so a reader never sees half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb" if isinstance(text, bytes) else "w") as file:
            file.write(text)
        os.chmod(temporary, 0o644)  # mkstemp's 0600 would hide results from other users
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def save_table(table: pd.DataFrame, name: str, profile: str, float_format: str = "{:.4g}") -> Path:
    """Write ``name``.csv, .md and .tex for ``profile``; returns the CSV path."""
    folder = paths.results_dir(profile) / "tables"
    csv = folder / f"{name}.csv"
    write_atomic(csv, table.to_csv(index=False))
    write_atomic(csv.with_suffix(".md"), table.to_markdown(index=False, floatfmt=".4g") + "\n")
    write_atomic(csv.with_suffix(".tex"), table.to_latex(index=False, float_format=float_format.format))
    print(f"saved table: {csv}")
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


def score_summary(scores: pd.DataFrame, thesis: pd.DataFrame | None = None,
                  protocols: dict[str, str] | None = None) -> pd.DataFrame:
    """One row per experiment from its test scores (columns ``label``, ``success_rate``,
    ``mean_steps``, one row per test): n, mean, SD (n − 1), max, min and the 95 % bootstrap
    interval of the mean success in %, the mean steps to the target, our protocol, then the
    thesis' numbers for the same row (matched on ``experiment`` = label) and its protocol."""
    rows = []
    for label, group in scores.groupby("label", sort=False):
        success = 100.0 * group["success_rate"].to_numpy()
        low, high = bootstrap_interval(success)
        rows.append({"experiment": label, "n": len(success), "mean": success.mean(),
                     "SD": success.std(ddof=1) if len(success) > 1 else float("nan"),
                     "max": success.max(), "min": success.min(), "CI95 low": low, "CI95 high": high,
                     "mean steps": group["mean_steps"].mean(),
                     "protocol": (protocols or {}).get(label, "")})
    table = pd.DataFrame(rows)
    if thesis is not None:
        renamed = thesis.rename(columns={c: f"thesis {c}" for c in thesis.columns if c != "experiment"})
        table = table.merge(renamed, on="experiment", how="left")
        text = [c for c in renamed.columns if c != "experiment" and not pd.api.types.is_numeric_dtype(renamed[c])]
        table[text] = table[text].fillna("")
    return table


def diagnosed_runs(records: dict[str, list[dict]]) -> pd.DataFrame:
    """One row per DDPG run with its test score and the diagnostics of its actor and critic early
    in training and at its end (:func:`reacher.algorithms.diagnostics.policy_diagnostics`)."""
    rows = []
    for name, runs in records.items():
        for record in runs:
            early, final = record["diagnostics"]["early"], record["diagnostics"]["final"]
            test = record["tests"][0]
            rows.append({"experiment": name, "variant": record["config"]["method"], "cell": record["label"],
                         "seed": record["seed"], "success_rate": test["success_rate"], "mean_steps": test["mean_steps"],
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
        "at a corner early": grouped["early at corner"].sum().astype(int).astype(str) + "/" + grouped.size().astype(str),
        "at a corner at the end": grouped["at corner"].sum().astype(int).astype(str) + "/" + grouped.size().astype(str),
        "agreement early": grouped["early agreement"].mean(), "agreement at the end": grouped["agreement"].mean(),
    }).reset_index()


def hybrid_summary(scores: pd.DataFrame, thesis_table: pd.DataFrame) -> pd.DataFrame:
    """tab:experimentsHybrid: :func:`score_summary` of the runs on the state models (labels
    "<experiment>, background <enabled>") beside the thesis' max and the mean, SD and min
    computed from its raw scores (:func:`reacher.thesis.hybrid_thesis_table`)."""
    thesis = thesis_table.assign(experiment=thesis_table["experiment"] + ", background " + thesis_table["background"])
    return score_summary(scores, thesis[["experiment", "max", "mean", "SD", "min"]])


def raw_scores_table(scores: pd.DataFrame, thesis_table: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per experiment: our raw scores (success in %, in run order), and the thesis' beside
    them where ``thesis_table`` has the row (columns ``experiment``, ``background``, ``raw``)."""
    ours = scores.groupby("label", sort=False)["success_rate"].apply(
        lambda s: ", ".join(f"{100 * v:.0f}" for v in s)).rename("ours").reset_index().rename(columns={"label": "experiment"})
    if thesis_table is None:
        return ours
    thesis = thesis_table.assign(experiment=thesis_table["experiment"] + ", background " + thesis_table["background"])
    return ours.merge(thesis[["experiment", "raw"]].rename(columns={"raw": "thesis"}), on="experiment", how="left")


def pretraining_table(records: dict[str, list[dict]]) -> pd.DataFrame:
    """One row per pretraining run: its model, held-out errors (angles in degrees on the circle,
    the target as a share of the arm's reach, the autoencoder's reconstruction MSE), last losses,
    batches per second and training time."""
    rows = []
    for name, runs in records.items():
        for record in runs:
            errors = record["errors"]
            losses = {f"final {k} loss": v[-1] for k, v in record["losses"].items() if k != "batch"}
            rows.append({"model": record["label"], "run": record["run"], "kind": record["config"]["kind"],
                         "batches": record["config"]["batches"], "shoulder error °": errors["shoulder_error_deg"],
                         "elbow error °": errors["elbow_error_deg"], "target error (reach)": errors["target_error_reach"],
                         "reconstruction MSE": errors.get("reconstruction_mse", float("nan")), **losses,
                         "batches/s": record["batches_per_second"], "training min": record["training_wall_time"] / 60})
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


def pixel_pretraining_table(records: dict[str, list[dict]]) -> pd.DataFrame:
    """One row per pretraining run of a pixel-only model: its held-out errors (:data:`PIXEL_ERRORS`;
    empty where the model has no such error), last losses, batches per second and training time."""
    rows = []
    for runs in records.values():
        for record in runs:
            errors = record["errors"]
            losses = {f"final {k} loss": v[-1] for k, v in record["losses"].items() if k != "batch"}
            rows.append({"model": record["label"], "run": record["run"], "memory": record["memory"],
                         "batches": record["config"]["batches"],
                         **{column: errors.get(key, float("nan")) for key, column in PIXEL_ERRORS.items()}, **losses,
                         "batches/s": record["batches_per_second"], "training min": record["training_wall_time"] / 60})
    return pd.DataFrame(rows)
