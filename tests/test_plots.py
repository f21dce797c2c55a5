"""What the figures draw (issue 44's review): cells on their grid, the search's winner marked, the
reference levels, no empty panels, n and the profile named (reacher/reporting/plots.py, and the
figures of reacher/reporting/environments.py and plots.py)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from reacher.reporting import plots  # noqa: E402
from reacher.reporting.plots import parallel_throughput_figure  # noqa: E402
from reacher.reporting.environments import constant_action_grid, grid_winner  # noqa: E402


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def test_the_constant_action_grid_centres_each_cell_on_its_action_and_marks_the_searchs_winner():
    values = np.linspace(-1, 1, 5, dtype=np.float32)
    rng = np.random.default_rng(0)
    grid = pd.DataFrame([(a, b) for a in values for b in values], columns=["shoulder", "elbow"])
    grid["success_rate"], grid["mean_steps"] = rng.uniform(0, 0.9, len(grid)), rng.uniform(300, 900, len(grid))
    grid.loc[7, "success_rate"] = grid.loc[12, "success_rate"] = 0.95  # a tie, broken by the fewer mean steps
    grid.loc[[7, 12], "mean_steps"] = [400.0, 350.0]
    figure = constant_action_grid(grid, episodes=4, tables_best=(1.0, 1.0))
    ax = figure.axes[0]
    mesh = ax.collections[0]
    coordinates = mesh.get_coordinates()  # (rows + 1, columns + 1, 2) edges
    centres_x = (coordinates[0, 1:, 0] + coordinates[0, :-1, 0]) / 2
    centres_y = (coordinates[1:, 0, 1] + coordinates[:-1, 0, 1]) / 2
    assert np.allclose(centres_x, values) and np.allclose(centres_y, values)
    star, diamond = ax.lines
    assert (star.get_xdata()[0], star.get_ydata()[0]) == pytest.approx(tuple(grid.loc[12, ["shoulder", "elbow"]]))
    assert (diamond.get_xdata()[0], diamond.get_ydata()[0]) == (1.0, 1.0)
    assert "the success tables' best constant action (1.00, 1.00)" in diamond.get_label()
    assert len(ax.get_xticks()) == 5
    # the winner the package's own search returns is the one this rule picks
    assert tuple(grid_winner(grid)[["shoulder", "elbow"]]) == tuple(grid.loc[12, ["shoulder", "elbow"]])


def test_the_reference_levels_merge_corners_of_equal_success():
    table = pd.DataFrame({"experiment": ["uniformly random policy", "best constant action", "corner (+1, +1)",
                                         "corner (+1, -1)", "corner (-1, +1)", "corner (-1, -1)", "DDPG baseline"],
                          "mean": [8.0, 92.0, 37.2, 20.4, 20.4, 37.2, 73.4]})
    assert plots.reference_success_levels(table) == {
        "random policy": 8.0, "best constant action": 92.0, "corners (+1, +1), (−1, −1)": 37.2,
        "corners (+1, −1), (−1, +1)": 20.4}


def test_a_figure_names_its_profile_once():
    figure, ax = plt.subplots()
    ax.set_title("a panel")
    plots.name_profile(figure, "full")
    plots.name_profile(figure, "full")
    assert [text.get_text() for text in figure.texts] == ["profile full"]
    named, ax = plt.subplots()
    ax.set_title("success (quick)")
    plots.name_profile(named, "quick")
    assert not named.texts and named._suptitle is None


def test_reconstructions_without_mean_removal_draw_no_empty_panel():
    frames = np.random.default_rng(0).integers(0, 256, (2, 64, 64), dtype=np.uint8)
    decoded = np.random.default_rng(1).uniform(0, 1, (2, 64, 64)).astype(np.float32)
    mean = np.full((64, 64), 0.1, dtype=np.float32)
    without = plots.reconstructions(frames, mean, decoded, mean_removal=False)
    assert len(without.axes) == 4 and all(ax.images for ax in without.axes)
    assert "without mean removal" in without._suptitle.get_text()
    with_mean = plots.reconstructions(frames, mean, decoded, mean_removal=True)
    assert len(with_mean.axes) == 10 and all(ax.images for ax in with_mean.axes)


def test_pretraining_losses_wrap_into_at_most_four_columns_with_words_and_y_labels():
    batches = np.arange(10)
    curves = {f"model {i} #0": pd.DataFrame({"batch": batches, loss: np.linspace(1, 0.1, 10) * (1 + i)})
              for i, loss in enumerate(["action", "kl", "next_code", "reconstruction", "state"])}
    figure = plots.pretraining_losses(curves)
    visible = [ax for ax in figure.axes if ax.get_visible()]
    columns = {round(ax.get_position().x0, 3) for ax in visible}
    assert len(visible) == 5 and len(columns) <= 4
    assert all(ax.get_ylabel() and "_" not in ax.get_title() for ax in visible)


def test_the_thesis_comparison_tells_the_profiles_apart_and_draws_the_reference_levels():
    table = pd.DataFrame([
        {"section": "6.1", "experiment": "asynchronous DDPG", "thesis mean": 74.7, "n": 5, "mean": 64.0, "low": 40.8,
         "high": 87.2, "interval": "bootstrap 95 %", "runs at a corner": "2 of 5", "records": "full",
         "our protocol": "5 runs", "thesis protocol": "15 runs"},
        {"section": "6.2", "experiment": "internal model", "thesis mean": 50.3, "n": 3, "mean": 44.7, "low": 36.0,
         "high": 55.0, "interval": "range (n < 5)", "runs at a corner": "0 of 3", "records": "quick",
         "our protocol": "3 runs", "thesis protocol": "3 runs"}])
    levels = {"random policy": 8.0, "best constant action": 96.8}
    figure = plots.thesis_comparison(table, levels, "full")
    assert "profile full" in figure._suptitle.get_text() and "quick" in figure._suptitle.get_text()
    labels = [text.get_text() for text in figure.legends[0].get_texts()]
    assert "ours, quick records: no full records of the row yet" in labels
    assert "random policy (8 %)" in labels and "best constant action (97 %)" in labels
    assert any(text.get_text() == "2 of 5 runs at a corner" for text in figure.axes[0].texts)
    assert {line.get_xdata()[0] for line in figure.axes[1].lines if line.get_linestyle() != "None"} >= {8.0, 96.8}


def test_the_ablation_figure_says_n_in_words_and_keeps_its_legend_off_the_points():
    runs = pd.DataFrame({"variant": ["async_ddpg"] * 2, "cell": ["as landed", "as landed"],
                         "mean_steps": [700.0, 650.0],
                         "at corner": [True, False], "early agreement": [0.5, 0.52], "agreement": [0.55, 0.6],
                         "early step": [2000, 2000]})
    figure = plots.ablation_figure(runs, {"random policy": 943.0})
    assert "n = 2 runs per cell" in figure._suptitle.get_text()
    assert all("async_ddpg" not in ax.get_title() and "asynchronous DDPG" in ax.get_title() for ax in figure.axes)
    assert all(ax.get_legend() is None for ax in figure.axes) and len(figure.legends) == 1


def test_the_parallel_throughput_figure_names_its_axis_and_each_legend_entry_once():
    rows = [("planar, state", "local", 1, 100.0)] + [("planar, state", mode, n, 50.0 * n) for n in (1, 2, 4)
                                                     for mode in ("AsyncEnvironment", "server")]
    figure = parallel_throughput_figure(pd.DataFrame(rows, columns=["environment", "mode", "N", "steps/s"]))
    labels = [text.get_text() for text in figure.legends[0].get_texts()]
    assert len(labels) == len(set(labels)) == 3
    assert figure.axes[0].get_xlabel().startswith("workers")
