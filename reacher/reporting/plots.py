"""Figures: saving them under their thesis labels, and the environment figures of notebook 01."""

from __future__ import annotations

import math
import textwrap
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Arc

from reacher import paths
from reacher.envs.kinematics import forward_kinematics
from reacher.reporting.success import every_run_at_a_corner

FIGURE_MESSAGE = "saved figure: "
"""Prefix of the line :func:`save_figure` prints; the notebook tests read it back."""


def save_figure(figure: Figure, label: str, profile: str = "quick") -> Path:
    """Write ``<label>.png`` (and a PDF beside it) into ``profile``'s figures folder
    (:func:`reacher.paths.figures_dir`), print where, and return the PNG path."""
    png = paths.figures_dir(profile) / f"{label}.png"
    figure.savefig(png, dpi=150, bbox_inches="tight")
    figure.savefig(png.with_suffix(".pdf"), bbox_inches="tight", metadata={"CreationDate": None})  # reproducible bytes
    print(f"{FIGURE_MESSAGE}{png}")
    return png


def frame_strip(frames: np.ndarray, titles: list[str]) -> Figure:
    """Frames (N, H, W) grey or (N, H, W, 3) colour side by side, pixels shown as they are."""
    figure, axes = plt.subplots(1, len(frames), figsize=(2.0 * len(frames), 2.3))
    for ax, frame, title in zip(np.atleast_1d(axes), frames, titles):
        ax.imshow(frame, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
        ax.set_title(title, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    figure.tight_layout()
    return figure


def labelled_physical_states(frame: np.ndarray, angles: np.ndarray, target: np.ndarray) -> Figure:
    """One planar frame (drawn over [-1, 1]²) with the four physical states marked and labelled."""
    figure, ax = plt.subplots(figsize=(5, 5))
    ax.imshow(frame, cmap="gray", vmin=0, vmax=255, extent=(-1, 1, -1, 1), interpolation="nearest")
    elbow, gripper = forward_kinematics(angles)
    shoulder, elbow_angle = angles
    colour = "tab:orange"
    # θ1 from the x axis to the first segment; θ2 from the first segment's extension to the second
    ax.plot([0, 0.3], [0, 0], ls="--", color=colour, lw=1)
    ax.add_patch(Arc((0, 0), 0.36, 0.36, theta1=min(0, math.degrees(shoulder)), theta2=max(0, math.degrees(shoulder)),
                     color=colour, lw=1.5))
    ax.annotate(r"$\theta_1$", xy=0.25 * np.array([math.cos(shoulder / 2), math.sin(shoulder / 2)]), color=colour, fontsize=14)
    ext = elbow + 0.25 * np.array([math.cos(shoulder), math.sin(shoulder)])
    ax.plot([elbow[0], ext[0]], [elbow[1], ext[1]], ls="--", color=colour, lw=1)
    start, end = sorted((math.degrees(shoulder), math.degrees(shoulder + elbow_angle)))
    ax.add_patch(Arc(tuple(elbow), 0.3, 0.3, theta1=start, theta2=end, color=colour, lw=1.5))
    middle = shoulder + elbow_angle / 2
    ax.annotate(r"$\theta_2$", xy=elbow + 0.2 * np.array([math.cos(middle), math.sin(middle)]), color=colour, fontsize=14)
    ax.plot([target[0], target[0]], [-1, target[1]], ls=":", color="tab:cyan", lw=1)
    ax.plot([-1, target[0]], [target[1], target[1]], ls=":", color="tab:cyan", lw=1)
    ax.annotate(f"target ({target[0]:.2f}, {target[1]:.2f})", xy=target + np.array([0.06, 0.06]), color="tab:cyan", fontsize=11)
    ax.annotate("gripper", xy=gripper + np.array([0.05, -0.1]), color="white", fontsize=10)
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(rf"$\theta_1/\pi$ = {shoulder / math.pi:.2f}, $\theta_2/\pi$ = {elbow_angle / math.pi:.2f}")
    figure.tight_layout()
    return figure


def learning_curves(records: dict[str, pd.DataFrame], window: int = 25, title: str = "") -> Figure:
    """Share of successful episodes over the last ``window`` episodes against the global step,
    one line per name (the thesis' fig:episodesPhysicalstates)."""
    figure, ax = plt.subplots(figsize=(7, 4))
    for name, record in records.items():
        record = record.sort_values("step")
        ax.plot(record["step"], record["success"].astype(float).rolling(window, min_periods=1).mean(), label=name)
    ax.set_xlabel("environment steps (all workers)")
    ax.set_ylabel(f"successful episodes, last {window}")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.legend()
    figure.tight_layout()
    return figure


def success_curve(record: pd.DataFrame, grid: np.ndarray, window: int = 25) -> np.ndarray:
    """One run's share of successful episodes over its last ``window`` episodes (fewer at the
    start), read at the global steps ``grid``; NaN before its first episode has ended."""
    record = record.sort_values("step")
    if record.empty:
        return np.full(len(grid), np.nan)
    share = record["success"].astype(float).rolling(window, min_periods=1).mean().to_numpy()
    steps = record["step"].to_numpy()
    curve = np.interp(grid, steps, share)
    curve[grid < steps[0]] = np.nan
    return curve


def success_curves(runs: dict[str, list[pd.DataFrame]], steps: int, window: int = 25, points: int = 200) -> Figure:
    """fig:episodesPhysicalstates: for each experiment, the mean over its runs of the share of
    successful episodes over the last ``window``, with a band of ± one SD across runs (a single
    run's curve alone, and the title says so)."""
    grid = np.linspace(0, steps, points)
    figure, ax = plt.subplots(figsize=(7, 4))
    for label, records in runs.items():
        if not records:
            continue
        curves = np.array([success_curve(record, grid, window) for record in records])
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns before the first episodes
            mean, sd = np.nanmean(curves, axis=0), np.nanstd(curves, axis=0)
        (line,) = ax.plot(grid, mean, label=f"{label} ({len(records)} run{'s' * (len(records) != 1)})")
        ax.fill_between(grid, np.clip(mean - sd, 0, 1), np.clip(mean + sd, 0, 1), color=line.get_color(), alpha=0.2)
    ax.set_xlabel("environment steps (all workers)")
    ax.set_ylabel(f"successful episodes, last {window}")
    ax.set_ylim(-0.02, 1.02)
    counts = {len(records) for records in runs.values() if records}
    ax.set_title(("one run per curve, no band" if counts == {1} else "mean over runs, band ± 1 SD")
                 + ": training episodes, with exploration noise (the test scores are the tables')", fontsize=9)
    ax.legend()
    figure.tight_layout()
    return figure


def ablation_figure(runs: pd.DataFrame, references: dict[str, float]) -> Figure:
    """Per variant (rows), each cell's runs: their test mean steps beside the reference policies'
    (``references``: label → mean steps, drawn as lines), and the critic's sign agreement with
    ∂r/∂a early in training (open) and at the end (filled), beside the 50 % of chance."""
    variants = list(dict.fromkeys(runs["variant"]))
    figure, axes = plt.subplots(len(variants), 2, figsize=(12, 3.2 * len(variants)), squeeze=False)
    for row, variant in zip(axes, variants):
        part = runs[runs["variant"] == variant]
        cells = list(dict.fromkeys(part["cell"]))
        where = {cell: i for i, cell in enumerate(cells)}
        x = part["cell"].map(where).to_numpy(dtype=float)
        jitter = np.random.default_rng(0).uniform(-0.12, 0.12, len(part))
        row[0].scatter(x + jitter, part["mean_steps"], c=np.where(part["at corner"], "tab:red", "tab:blue"), s=18)
        for (label, steps), style in zip(references.items(), ("--", ":", "-.", "-")):
            row[0].axhline(steps, color="grey", linestyle=style, linewidth=1, label=f"{label} ({steps:.0f})")
        row[0].set_ylabel("test mean steps")
        row[0].set_title(f"{variant}: red = ends at a corner")
        row[0].legend(fontsize=6, loc="best")
        row[1].scatter(x - 0.1, part["early agreement"], facecolors="none", edgecolors="tab:blue", s=18,
                       label=f"at step {int(part['early step'].iloc[0]):,}")
        row[1].scatter(x + 0.1, part["agreement"], color="tab:blue", s=18, label="at the end")
        row[1].axhline(0.5, color="grey", linestyle="--", linewidth=1)
        row[1].set_ylabel("sign ∂Q/∂a = sign ∂r/∂a")
        row[1].set_title(f"{variant}: the critic's action gradient")
        row[1].legend(fontsize=7)
        for ax in row:
            ax.set_xticks(range(len(cells)))
            ax.set_xticklabels(cells, rotation=25, ha="right", fontsize=7)
    figure.tight_layout()
    return figure


def _draw_states(ax, states: np.ndarray, colour: str, label: str) -> None:
    """The arm (base, elbow, gripper) and the target of physical states (angles/π, target x, y)."""
    elbow, gripper = forward_kinematics(np.asarray(states[:2], dtype=np.float64) * math.pi)
    ax.plot([0, elbow[0], gripper[0]], [0, elbow[1], gripper[1]], "-o", color=colour, lw=1.2, ms=2.5, label=label)
    ax.plot(states[2], states[3], "x", color=colour, ms=7, mew=1.8)


def state_predictions(frames: np.ndarray, true_states: np.ndarray, predicted: dict[str, np.ndarray]) -> Figure:
    """Held-out frames (columns) with the true arm and target (green) and each model's prediction
    drawn over them (one row per model, ``predicted``: label → (N, 4) states)."""
    rows, columns = len(predicted), len(frames)
    figure, axes = plt.subplots(rows, columns, figsize=(1.9 * columns + 1.6, 2.0 * rows + 0.4), squeeze=False)
    for row, (label, states) in enumerate(predicted.items()):
        for column in range(columns):
            ax = axes[row, column]
            ax.imshow(frames[column], cmap="gray", vmin=0, vmax=255, extent=(-1, 1, -1, 1), interpolation="nearest")
            _draw_states(ax, true_states[column], "tab:green", "true")
            _draw_states(ax, states[column], "tab:red", "predicted")
            ax.set_xlim(-1, 1)
            ax.set_ylim(-1, 1)
            ax.set_xticks([])
            ax.set_yticks([])
            if column == 0:  # wrapped and horizontal, so that long model names do not overlap
                ax.set_ylabel(textwrap.fill(label, 22), fontsize=7, rotation=0, ha="right", va="center")
    axes[0, 0].legend(loc="lower left", fontsize=6, framealpha=0.6)
    figure.tight_layout()
    return figure


def reconstructions(frames: np.ndarray, mean_frame: np.ndarray, decoded: np.ndarray, mean_removal: bool) -> Figure:
    """fig:fullAutoencoderPrediction's columns for each frame (a row): input, input − mean,
    reconstruction, mean, reconstruction + mean. ``decoded`` is the decoder's output in [0, 1]
    (centred where ``mean_removal``); without mean removal the two centred columns are empty.
    Grey frames are (N, S, S), colour ones (N, S, S, 3) with ``decoded`` channels last; a centred
    colour image is shown as (x + 1) / 2."""
    titles = ["input", "input − mean", "reconstruction", "mean", "reconstruction + mean"]
    figure, axes = plt.subplots(len(frames), 5, figsize=(9, 1.9 * len(frames)), squeeze=False)
    for row, (frame, output) in enumerate(zip(frames, decoded)):
        x = frame.astype(np.float32) / 255.0
        images = [x, x - mean_frame if mean_removal else None, output, mean_frame if mean_removal else None,
                  output + mean_frame if mean_removal else None]
        for column, image in enumerate(images):
            ax = axes[row, column]
            if image is not None:
                centred = column in (1, 2) and mean_removal
                if image.ndim == 3:  # colour
                    ax.imshow(np.clip((image + 1) / 2 if centred else image, 0, 1), interpolation="nearest")
                else:
                    ax.imshow(image, cmap="gray", vmin=-1 if centred else 0, vmax=1, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(titles[column], fontsize=8)
    figure.tight_layout()
    return figure


def pretraining_losses(curves: dict[str, pd.DataFrame]) -> Figure:
    """Each pretraining's losses against its batches (log scale), one panel per loss; a loss whose
    curves lie orders of magnitude apart (a VAE's summed error beside mean squared errors) gets a
    panel per scale. One colour per pretraining throughout, named in one legend below."""
    colours = {label: f"C{i % 10}" for i, label in enumerate(curves)}
    losses = sorted({c for frame in curves.values() for c in frame.columns if c != "batch"})
    panels = []
    for loss in losses:
        members = sorted(((label, frame) for label, frame in curves.items() if loss in frame),
                         key=lambda member: float(np.nanmedian(member[1][loss])))
        groups = [[members[0]]]
        for member in members[1:]:
            scale = float(np.nanmedian(groups[-1][0][1][loss]))
            (groups.append([member]) if float(np.nanmedian(member[1][loss])) > 100 * scale else groups[-1].append(member))
        panels += [(loss, group, len(groups) > 1) for group in groups]
    figure, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 3.8), squeeze=False)
    for ax, (loss, group, split) in zip(axes[0], panels):
        for label, frame in group:
            ax.plot(frame["batch"], frame[loss], label=label, lw=1, color=colours[label])
        ax.set_yscale("log")
        ax.set_xlabel("batch")
        names = ", ".join(label for label, _ in group)
        ax.set_title(f"{loss} loss" + (f"\n({names}: own scale)" if split else ""), fontsize=9)
    handles = {label: plt.Line2D([], [], color=colour, lw=1.5) for label, colour in colours.items()}
    figure.legend(handles.values(), handles.keys(), loc="lower center", ncol=min(3, len(handles)), fontsize=7,
                  frameon=False)
    figure.tight_layout(rect=(0, 0.06 * ((len(handles) + 2) // 3), 1, 1))
    return figure


def thesis_comparison(table: pd.DataFrame) -> Figure:
    """For each thesis row (``reacher.reporting.appendix.comparison_table``), the thesis' mean (a cross) and
    ours with its interval (a dot and a bar; none for one run), one panel per section; beside each
    row our n, the interval's kind, the runs at a corner and both budgets."""
    sections = list(dict.fromkeys(table["section"]))
    heights = [max(1.5, 0.5 * (table["section"] == s).sum()) for s in sections]
    figure, axes = plt.subplots(len(sections), 1, figsize=(13, sum(heights) + 0.8), squeeze=False,
                                gridspec_kw={"height_ratios": heights})
    for ax, section in zip(axes[:, 0], sections):
        rows = table[table["section"] == section].reset_index(drop=True)
        y = np.arange(len(rows))[::-1]
        ax.scatter(rows["thesis mean"], y, marker="x", color="tab:gray", s=40, label="thesis (mean)", zorder=3)
        ours = (rows["n"] > 0).to_numpy()
        low = (rows["mean"] - rows["low"]).fillna(0).clip(lower=0)
        high = (rows["high"] - rows["mean"]).fillna(0).clip(lower=0)
        ax.errorbar(rows["mean"][ours], y[ours], xerr=[low[ours], high[ours]], fmt="o", color="tab:blue", capsize=3,
                    label="ours (mean, interval: bootstrap 95 % from n = 5, range below)", zorder=4)
        at_corner = ours & rows["runs at a corner"].map(every_run_at_a_corner).to_numpy()
        ax.scatter(rows["mean"][at_corner], y[at_corner], color="tab:red", s=40, zorder=5,
                   label="ours, every run at a corner")
        for yi, row in zip(y, rows.rename(columns=lambda c: c.replace(' ', '_')).itertuples()):
            note = (f"n = {row.n} ({row.interval}); runs at a corner: {row.runs_at_a_corner}\n"
                    if row.n > 0 else "no runs yet\n") + f"ours: {row.our_protocol}\nthesis: {row.thesis_protocol}"
            ax.annotate(note, (1.01, yi), xycoords=("axes fraction", "data"), va="center", fontsize=5.5,
                        color="tab:red" if row.n == 0 else "black", annotation_clip=False)
        ax.set_yticks(y)
        ax.set_yticklabels(rows["experiment"], fontsize=7)
        ax.set_xlim(-2, 102)
        ax.set_title(f"thesis {section}", fontsize=9, loc="left")
        ax.grid(axis="x", alpha=0.3)
    axes[-1, 0].set_xlabel("test success (%)")
    axes[0, 0].legend(fontsize=7, loc="best")
    figure.tight_layout(rect=(0, 0, 0.62, 1))
    return figure
