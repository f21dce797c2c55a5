"""Figures: saving them under their thesis labels, and the environment figures of notebook 01."""

from __future__ import annotations

import math
import re
import textwrap
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.patches import Arc

from reacher import paths
from reacher.envs.kinematics import forward_kinematics
from reacher.experiments.sections import Section
from reacher.reporting.success import corner_count, every_run_at_a_corner

FIGURE_MESSAGE = "saved figure: "
"""Prefix of the line :func:`save_figure` prints; the notebook tests read it back."""


def save_figure(figure: Figure, label: str, profile: str | Section = "quick") -> Path | None:
    """Write ``<label>.png`` (and a PDF beside it) into ``profile``'s figures folder
    (:func:`reacher.paths.figures_dir`), print where, and return the PNG path. A figure whose
    titles do not name ``profile`` gets it in its heading first (:func:`name_profile`). For a
    notebook section (:class:`~reacher.experiments.Section`): its notebook's profile, and only
    where it shows that profile's records (else nothing is written: None)."""
    if isinstance(profile, Section):
        if not profile.saves:
            return None
        profile = profile.asked.name
    name_profile(figure, profile)
    png = paths.figures_dir(profile) / f"{label}.png"
    figure.savefig(png, dpi=150, bbox_inches="tight")
    figure.savefig(png.with_suffix(".pdf"), bbox_inches="tight", metadata={"CreationDate": None})  # reproducible bytes
    print(f"{FIGURE_MESSAGE}{paths.shown(png)}")
    return png


def _titles(figure: Figure) -> list[str]:
    suptitle = figure._suptitle.get_text() if figure._suptitle is not None else ""
    return [suptitle, *(ax.get_title(loc) for ax in figure.axes for loc in ("left", "center", "right")),
            *(text.get_text() for text in figure.texts)]


def name_profile(figure: Figure, profile: str) -> None:
    """Say which profile's records a figure draws, unless one of its titles already names it: after
    its suptitle where it has one, else in a heading line above everything."""
    if any(re.search(rf"\b{re.escape(profile)}\b", title) for title in _titles(figure)):
        return
    if figure._suptitle is not None and figure._suptitle.get_text():
        figure._suptitle.set_text(f"{figure._suptitle.get_text()} (profile {profile})")
    elif isinstance(figure.get_layout_engine(), ConstrainedLayoutEngine):  # it makes room for a suptitle
        figure.suptitle(f"profile {profile}", fontsize=10)
    else:  # laid out already: above everything, where the tight bounding box of save_figure takes it in
        figure.text(0.5, 1.0, f"profile {profile}", ha="center", va="bottom", fontsize=10)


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
    ax.annotate(r"$\theta_1$", xy=0.25 * np.array([math.cos(shoulder / 2), math.sin(shoulder / 2)]), color=colour,
                fontsize=14)
    ext = elbow + 0.25 * np.array([math.cos(shoulder), math.sin(shoulder)])
    ax.plot([elbow[0], ext[0]], [elbow[1], ext[1]], ls="--", color=colour, lw=1)
    start, end = sorted((math.degrees(shoulder), math.degrees(shoulder + elbow_angle)))
    ax.add_patch(Arc(tuple(elbow), 0.3, 0.3, theta1=start, theta2=end, color=colour, lw=1.5))
    middle = shoulder + elbow_angle / 2
    ax.annotate(r"$\theta_2$", xy=elbow + 0.2 * np.array([math.cos(middle), math.sin(middle)]), color=colour,
                fontsize=14)
    ax.plot([target[0], target[0]], [-1, target[1]], ls=":", color="tab:cyan", lw=1)
    ax.plot([-1, target[0]], [target[1], target[1]], ls=":", color="tab:cyan", lw=1)
    ax.annotate(f"target ({target[0]:.2f}, {target[1]:.2f})", xy=target + np.array([0.06, 0.06]), color="tab:cyan",
                fontsize=11)
    ax.annotate("gripper", xy=gripper + np.array([0.05, -0.1]), color="white", fontsize=10)
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(rf"$\theta_1/\pi$ = {shoulder / math.pi:.2f}, $\theta_2/\pi$ = {elbow_angle / math.pi:.2f}")
    figure.tight_layout()
    return figure


REFERENCE_STYLES = (("--", "tab:gray"), (":", "tab:green"), ("-.", "tab:orange"),
                    ((0, (5, 1, 1, 1, 1, 1)), "tab:purple"), ((0, (1, 3)), "tab:brown"))
"""Line styles and colours of the reference levels, in the order a figure gets them (no red: corner runs are red)."""


def reference_success_levels(table: pd.DataFrame) -> dict[str, float]:
    """The reference levels of success (%) in a table with the reference rows of
    :func:`reacher.reporting.success.success_table` or :func:`~reacher.reporting.success.score_summary`
    of :func:`~reacher.reporting.success.reference_scores` (``experiment``, ``mean``): the uniformly
    random policy, the best constant action and the corners, corners of equal success as one level
    (the pairs (+1, +1), (−1, −1) and (+1, −1), (−1, +1) score alike on the same episodes)."""
    from reacher.learning.evaluation import CORNERS
    from reacher.reporting.success import CONSTANT_LABEL, RANDOM_LABEL, corner_label

    rows = table.set_index("experiment")["mean"]
    levels = {name: float(rows[label])
              for name, label in (("random policy", RANDOM_LABEL), ("best constant action", CONSTANT_LABEL))
              if label in rows.index}
    corners: dict[float, list[str]] = {}
    for corner in CORNERS:
        if corner_label(corner) in rows.index:
            corners.setdefault(round(float(rows[corner_label(corner)]), 6), []).append(
                f"({corner[0]:+.0f}, {corner[1]:+.0f})".replace("-", "−"))
    levels |= {f"corner{'s' * (len(names) > 1)} {', '.join(names)}": level for level, names in corners.items()}
    return levels


def _reference_lines(ax, references: dict[str, float], horizontal: bool, scale: float = 1.0, unit: str = " %") -> list:
    """``references`` (label → level) as lines across ``ax`` (:data:`REFERENCE_STYLES`); returns their legend
    handles."""
    handles = []
    for (label, level), (style, colour) in zip(references.items(), REFERENCE_STYLES):
        draw = ax.axhline if horizontal else ax.axvline
        handles.append(draw(level * scale, color=colour, linestyle=style, linewidth=1.2, alpha=0.8, zorder=1,
                            label=f"{label} ({level:.0f}{unit})"))
    return handles


def learning_curves(records: dict[str, pd.DataFrame], window: int = 25, title: str = "",
                    references: dict[str, float] | None = None) -> Figure:
    """Share of successful episodes over the last ``window`` episodes against the global step,
    one line per name, each one run (the legend says so); ``references``: label → test success
    (%) of the reference policies, drawn as lines where given."""
    figure, ax = plt.subplots(figsize=(7, 4.6), layout="constrained")
    for name, record in records.items():
        record = record.sort_values("step")
        ax.plot(record["step"], record["success"].astype(float).rolling(window, min_periods=1).mean(),
                label=f"{name} (1 run)")
    _reference_lines(ax, references or {}, horizontal=True, scale=0.01, unit=" % on its tests")
    ax.set_xlabel("environment steps (all workers)")
    ax.set_ylabel(f"successful episodes, last {window}")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{title}\none run per curve (n = 1): training episodes, with exploration noise" if title else
                 "one run per curve (n = 1): training episodes, with exploration noise", fontsize=10)
    figure.legend(loc="outside lower center", ncol=2, fontsize=8, frameon=False)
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


def success_curves(runs: dict[str, list[pd.DataFrame]], steps: int, window: int = 25, points: int = 200,
                   references: dict[str, float] | None = None) -> Figure:
    """fig:episodesPhysicalstates: for each experiment, the mean over its runs of the share of
    successful episodes over the last ``window``, with a band of ± one SD across runs (a single
    run's curve alone, and the title says so); ``references``: label → test success (%) of the
    reference policies (:func:`reference_success_levels`), drawn as lines where given."""
    grid = np.linspace(0, steps, points)
    figure, ax = plt.subplots(figsize=(7, 4.8), layout="constrained")
    for label, records in runs.items():
        if not records:
            continue
        curves = np.array([success_curve(record, grid, window) for record in records])
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns before the first episodes
            mean, sd = np.nanmean(curves, axis=0), np.nanstd(curves, axis=0)
        (line,) = ax.plot(grid, mean, label=f"{label} ({len(records)} run{'s' * (len(records) != 1)})")
        ax.fill_between(grid, np.clip(mean - sd, 0, 1), np.clip(mean + sd, 0, 1), color=line.get_color(), alpha=0.2)
    _reference_lines(ax, references or {}, horizontal=True, scale=0.01, unit=" % on its tests")
    ax.set_xlabel("environment steps (all workers)")
    ax.set_ylabel(f"successful episodes, last {window}")
    ax.set_ylim(-0.02, 1.02)
    counts = {len(records) for records in runs.values() if records}
    ax.set_title(("one run per curve, no band" if counts == {1} else "mean over runs, band ± 1 SD")
                 + ": training episodes, with exploration noise (the test scores are the tables')", fontsize=9)
    figure.legend(loc="outside lower center", ncol=2, fontsize=8, frameon=False)
    return figure


def _variant_words(variant: str) -> str:
    """An ablation variant's code name (``async_ddpg``) in words: its physical-state experiment's label."""
    from reacher.experiments import EXPERIMENTS

    experiment = EXPERIMENTS.get(f"physical_{variant}")
    return experiment.label if experiment is not None else variant.replace("_", " ")


def ablation_figure(runs: pd.DataFrame, references: dict[str, float]) -> Figure:
    """Per variant (rows), each cell's runs: their test mean steps beside the reference policies'
    (``references``: label → mean steps, drawn as lines), and the critic's sign agreement with
    ∂r/∂a early in training (open) and at the end (filled), beside the 50 % of chance. Each cell's
    n runs under its name, the variants in words, one legend below the panels."""
    from matplotlib.lines import Line2D

    variants = list(dict.fromkeys(runs["variant"]))
    sizes = sorted(set(runs.groupby(["variant", "cell"]).size()))
    figure, axes = plt.subplots(len(variants), 2, figsize=(12, 3.6 * len(variants) + 1.2), squeeze=False,
                                layout="constrained")
    for row, variant in zip(axes, variants):
        part = runs[runs["variant"] == variant]
        cells = list(dict.fromkeys(part["cell"]))
        counts = part.groupby("cell").size()
        where = {cell: i for i, cell in enumerate(cells)}
        x = part["cell"].map(where).to_numpy(dtype=float)
        jitter = np.random.default_rng(0).uniform(-0.12, 0.12, len(part))
        words = _variant_words(variant)
        row[0].scatter(x + jitter, part["mean_steps"], c=np.where(part["at corner"], "tab:red", "tab:blue"), s=18,
                       zorder=3)
        lines = _reference_lines(row[0], references, horizontal=True, unit=" steps")
        row[0].set_ylabel("test mean steps")
        row[0].set_title(f"{words}: each run's test mean steps", fontsize=10)
        row[1].scatter(x - 0.1, part["early agreement"], facecolors="none", edgecolors="tab:blue", s=18, zorder=3)
        row[1].scatter(x + 0.1, part["agreement"], color="tab:blue", s=18, zorder=3)
        row[1].axhline(0.5, color="grey", linestyle="--", linewidth=1)
        row[1].set_ylabel("share with sign ∂Q/∂a = sign ∂r/∂a", fontsize=9)
        row[1].set_title(f"{words}: the critic's action gradient against the reward's", fontsize=10)
        for ax in row:
            ax.set_xticks(range(len(cells)))
            ax.set_xticklabels([cell if len(sizes) == 1 else f"{cell} (n = {counts[cell]})" for cell in cells],
                               rotation=25, ha="right", fontsize=7)
            ax.set_xlim(-0.5, len(cells) - 0.5)
    early = int(runs["early step"].iloc[0])
    handles = [Line2D([], [], ls="", marker="o", color="tab:blue", label="a run: test mean steps"),
               Line2D([], [], ls="", marker="o", color="tab:red", label="a run whose actor ends at a corner"),
               *lines,
               Line2D([], [], ls="", marker="o", mfc="none", mec="tab:blue", label=f"agreement at step {early:,}"),
               Line2D([], [], ls="", marker="o", color="tab:blue", label="agreement at the end"),
               Line2D([], [], color="grey", ls="--", lw=1, label="agreement by chance (0.5)")]
    figure.suptitle("Ablation of the parallel variants' corner policies (not in the thesis): "
                    + (f"n = {sizes[0]} run{'s' * (sizes[0] != 1)} per cell" if len(sizes) == 1 else
                       f"n = {sizes[0]}–{sizes[-1]} runs per cell (each cell's under its name)"), fontsize=11)
    figure.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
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
    (centred where ``mean_removal``). Without mean removal there is no mean to subtract or add
    back: only input and reconstruction are drawn, and the title says why. Grey frames are
    (N, S, S), colour ones (N, S, S, 3) with ``decoded`` channels last; a centred colour image is
    shown as (x + 1) / 2."""
    titles = (["input", "input − mean", "reconstruction", "mean", "reconstruction + mean"] if mean_removal
              else ["input", "reconstruction"])
    figure, axes = plt.subplots(len(frames), len(titles), figsize=(1.8 * len(titles) + 0.4, 1.9 * len(frames) + 0.5),
                                squeeze=False)
    for row, (frame, output) in enumerate(zip(frames, decoded)):
        x = frame.astype(np.float32) / 255.0
        images = [x, x - mean_frame, output, mean_frame, output + mean_frame] if mean_removal else [x, output]
        for column, image in enumerate(images):
            ax = axes[row, column]
            centred = mean_removal and column in (1, 2)
            if image.ndim == 3:  # colour
                ax.imshow(np.clip((image + 1) / 2 if centred else image, 0, 1), interpolation="nearest")
            else:
                ax.imshow(image, cmap="gray", vmin=-1 if centred else 0, vmax=1, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(titles[column], fontsize=8)
    figure.suptitle("with mean removal: centred columns drawn over [−1, 1]" if mean_removal else
                    "without mean removal: input and reconstruction only\n(no mean is subtracted or added back)",
                    fontsize=9)
    figure.tight_layout()
    return figure


LOSS_WORDS: dict[str, tuple[str, str]] = {
    "state": ("state loss: the physical states predicted", "mean squared error of the 4 states"),
    "reconstruction": ("reconstruction loss: the frame reconstructed", "squared error of the pixels"),
    "kl": ("KL divergence of the VAE's code from N(0, I)", "KL divergence per frame (nats)"),
    "action": ("action loss: the action between two frames", "mean squared error of the 2 actions"),
    "next_code": ("next-code loss: the next frame's code predicted", "mean squared error of the code"),
}
"""Each pretraining loss (a key of the models' ``losses``) in words: its panel's title and y label."""


def pretraining_losses(curves: dict[str, pd.DataFrame], columns: int = 4) -> Figure:
    """Each pretraining's losses against its batches (log scale), one panel per loss (titles and y
    labels in words, :data:`LOSS_WORDS`), at most ``columns`` panels a row, rows balanced; a loss whose curves lie
    orders of magnitude apart (a VAE's summed error beside mean squared errors) gets a panel per
    scale. One colour per pretraining throughout, named in one legend below (``#i``: its run)."""
    colours = {label: f"C{i % 10}" for i, label in enumerate(curves)}
    losses = sorted({c for frame in curves.values() for c in frame.columns if c != "batch"})
    panels = []
    for loss in losses:
        members = sorted(((label, frame) for label, frame in curves.items() if loss in frame),
                         key=lambda member: float(np.nanmedian(member[1][loss])))
        groups = [[members[0]]]
        for member in members[1:]:
            scale = float(np.nanmedian(groups[-1][0][1][loss]))
            (groups.append([member]) if float(np.nanmedian(member[1][loss])) > 100 * scale
             else groups[-1].append(member))
        panels += [(loss, group, len(groups) > 1) for group in groups]
    rows = math.ceil(len(panels) / columns)
    columns = math.ceil(len(panels) / rows)  # balanced: 5 panels as 3 + 2, not 4 + 1
    figure, axes = plt.subplots(rows, columns, figsize=(4.4 * columns, 3.4 * rows + 0.8), squeeze=False,
                                layout="constrained")
    for i, (ax, (loss, group, split)) in enumerate(zip(axes.flat, panels)):
        for label, frame in group:
            ax.plot(frame["batch"], frame[loss], label=label, lw=1, color=colours[label])
        ax.set_yscale("log")
        ax.set_xlabel("batch")
        title, ylabel = LOSS_WORDS.get(loss, (f"{loss.replace('_', ' ')} loss", "loss"))
        ax.set_ylabel(f"{textwrap.fill(ylabel, 38)}\n(log scale)", fontsize=8)
        names = ", ".join(label for label, _ in group)
        larger = split and i > 0 and panels[i - 1][0] == loss  # the loss's panels go from the smallest scale up
        scale = "on its own scale, ≥ 100× the other panel's" if larger else "on its own scale"
        ax.set_title(title + (f"\n{textwrap.fill(f'{scale}: {names}', 56)}" if split else ""), fontsize=9)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    handles = {label: plt.Line2D([], [], color=colour, lw=1.5) for label, colour in colours.items()}
    figure.legend(handles.values(), handles.keys(), loc="outside lower center", ncol=min(3, len(handles)), fontsize=7,
                  frameon=False, title="pretraining (#: its run)", title_fontsize=7)
    return figure


def thesis_comparison(table: pd.DataFrame, references: dict[str, float] | None = None,
                      profile: str | None = None) -> Figure:
    """For each thesis row (``reacher.reporting.appendix.comparison_table``), the thesis' mean (a cross) and
    ours with its interval (a marker and a bar; none for one run), one panel per section; beside each
    row our n, the interval's kind, the runs at a corner, the profile whose records it reads and both
    budgets. ``profile``: the figure's (its title names it); a row read from another profile's
    records (column ``records``) gets a hollow square instead of a dot, and the legend says whose.
    ``references``: label → success (%) of the reference policies (:func:`reference_success_levels`),
    drawn as lines in every panel. A row with every run at a corner is red, one with some
    half red and annotated "k of n runs at a corner"."""
    from matplotlib.lines import Line2D

    sources = list(dict.fromkeys(source for source in table["records"] if source))
    profile = profile or (sources[0] if sources else "")
    markers = {source: ("o", "tab:blue") if source == profile else ("s", "white") for source in [profile, *sources]}
    sections = list(dict.fromkeys(table["section"]))

    def note(row) -> str:
        head = (f"n = {row.n} ({row.interval}); runs at a corner: {row.runs_at_a_corner}; records: {row.records}"
                if row.n > 0 else "no runs yet")
        return "\n".join([head, *textwrap.wrap(f"ours: {row.our_protocol}", 95, subsequent_indent="   "),
                          *textwrap.wrap(f"thesis: {row.thesis_protocol}", 95, subsequent_indent="   ")])

    notes = {section: [note(row) for row in table[table["section"] == section].rename(
        columns=lambda c: c.replace(" ", "_")).itertuples()] for section in sections}
    heights = [max(1.6, sum(0.16 * (text.count("\n") + 1) + 0.12 for text in notes[s])) for s in sections]
    figure, axes = plt.subplots(len(sections), 1, figsize=(15, sum(heights) + 2.4), squeeze=False,
                                gridspec_kw={"height_ratios": heights}, layout="constrained")
    for ax, section in zip(axes[:, 0], sections):
        rows = table[table["section"] == section].reset_index(drop=True)
        y = np.arange(len(rows))[::-1]
        _reference_lines(ax, references or {}, horizontal=False)
        ax.scatter(rows["thesis mean"], y, marker="x", color="tab:gray", s=40, zorder=3)
        ours = (rows["n"] > 0).to_numpy()
        low = (rows["mean"] - rows["low"]).fillna(0).clip(lower=0)
        high = (rows["high"] - rows["mean"]).fillna(0).clip(lower=0)
        ax.errorbar(rows["mean"][ours], y[ours], xerr=[low[ours], high[ours]], fmt="none", ecolor="tab:blue",
                    capsize=3, zorder=4)
        for i in np.flatnonzero(ours):
            row = rows.iloc[i]
            marker, face = markers[row["records"]]
            count = corner_count(row["runs at a corner"])
            every, some = every_run_at_a_corner(row["runs at a corner"]), count is not None and 0 < count[0] < count[1]
            colour = "tab:red" if every or some else "tab:blue"
            ax.plot(row["mean"], y[i], marker=marker, ms=7, ls="", mec=colour, zorder=5,
                    mfc=colour if every or some or face != "white" else "white",
                    fillstyle="left" if some else "full", markerfacecoloralt="white")
            if some:
                ax.annotate(f"{count[0]} of {count[1]} runs at a corner", (row["mean"], y[i]), xytext=(0, 7),
                            textcoords="offset points", ha="center", va="bottom", fontsize=8, color="tab:red", zorder=6)
        for yi, text, n in zip(y, notes[section], rows["n"]):
            ax.annotate(text, (1.01, yi), xycoords=("axes fraction", "data"), va="center", fontsize=7,
                        color="tab:red" if n == 0 else "black", annotation_clip=False)
        ax.set_yticks(y)
        ax.set_yticklabels(rows["experiment"], fontsize=8)
        ax.set_ylim(-0.6, len(rows) - 0.4)
        ax.set_xlim(-2, 102)
        ax.set_title(f"thesis {section}", fontsize=10, loc="left")
        ax.grid(axis="x", alpha=0.3)
    axes[-1, 0].set_xlabel("test success (%)")
    others = [source for source in sources if source != profile]
    handles = [Line2D([], [], ls="", marker="x", color="tab:gray", label="thesis (mean)"),
               Line2D([], [], ls="-", marker="o", color="tab:blue",
                      label=f"ours, {profile} records (mean and interval)")]
    handles += [Line2D([], [], ls="-", marker="s", color="tab:blue", mfc="white",
                       label=f"ours, {source} records: no {profile} records of the row yet") for source in others]
    handles += [Line2D([], [], ls="", marker="o", color="tab:red", label="ours, every run at a corner"),
                Line2D([], [], ls="", marker="o", color="tab:red", fillstyle="left", markerfacecoloralt="white",
                       label="ours, some runs at a corner (how many: above it)")]
    handles += [Line2D([], [], color=colour, ls=style, lw=1.2, label=f"{label} ({level:.0f} %)")
                for (label, level), (style, colour) in zip((references or {}).items(), REFERENCE_STYLES)]
    figure.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    mixed = (f"; rows without {profile} records from the {' and '.join(others)} profile's (hollow squares)"
             if others else "")
    figure.suptitle(f"The thesis' chapter 6 against ours, profile {profile}{mixed}\nour interval: bootstrap 95 % "
                    "from n = 5, the range for n = 2–4, none for n = 1; lines: the reference policies' test success",
                    fontsize=10)
    return figure


def parallel_throughput_figure(throughput: pd.DataFrame) -> Figure:
    """fig:parallelThroughput from :func:`reacher.experiments.benchmarks.parallel_throughput`'s rows
    (``environment``, ``mode``, ``N``, ``steps/s``): per environment (a panel), the steps per
    second of all N workers together against N, one line per mode, and one local environment's
    rate (dashed); one legend for all panels, naming each entry once."""
    from matplotlib.lines import Line2D

    environments = list(dict.fromkeys(throughput["environment"]))
    modes = [mode for mode in dict.fromkeys(throughput["mode"]) if mode != "local"]
    colours = {mode: f"C{i}" for i, mode in enumerate(modes)}
    counts = sorted(set(throughput.loc[throughput["mode"] != "local", "N"]))
    figure, axes = plt.subplots(1, len(environments), figsize=(4.2 * len(environments), 3.6), squeeze=False,
                                layout="constrained")
    for ax, environment in zip(axes[0], environments):
        rows = throughput[throughput["environment"] == environment]
        for mode in modes:
            part = rows[rows["mode"] == mode].sort_values("N")
            ax.plot(part["N"], part["steps/s"], marker="o", color=colours[mode])
        for rate in rows.loc[rows["mode"] == "local", "steps/s"]:
            ax.axhline(rate, color="grey", ls="--", lw=1.2)
        ax.set_xscale("log", base=2)
        ax.set_xticks(counts, [str(n) for n in counts])
        ax.minorticks_off()
        ax.set_ylim(bottom=0)
        ax.set_xlabel("workers (environments stepped in parallel)")
        ax.set_title(environment, fontsize=10)
    axes[0, 0].set_ylabel("environment steps per second,\nall workers together")
    words = {"AsyncEnvironment": "AsyncEnvironment (one child process per worker)",
             "server": "server (one client per worker, one simulation server)"}
    handles = [Line2D([], [], marker="o", color=colours[mode], label=words.get(mode, mode)) for mode in modes]
    handles.append(Line2D([], [], color="grey", ls="--", lw=1.2, label="one local environment, no worker"))
    figure.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8, frameon=False)
    return figure
