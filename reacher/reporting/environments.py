"""What notebook 01 shows of the environments' measurements (:mod:`reacher.experiments.environment_checks`):
the reference policies beside the prototype's, and the figure of the best constant action's grid search."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from reacher.reporting.thesis import PROTOTYPE_REFERENCE_POLICIES


def beside_prototype(references: pd.DataFrame) -> pd.DataFrame:
    """The reference policies' table (:func:`reacher.experiments.environment_checks.reference_policies`)
    beside the prototype's figures (docs/design.md §6), policy by policy."""
    return references.merge(PROTOTYPE_REFERENCE_POLICIES, on="policy")


def _cell_edges(centres: np.ndarray) -> np.ndarray:
    """The edges of cells around sorted ``centres``: halfway between neighbours, half a step beyond the ends."""
    centres = np.asarray(centres, dtype=float)
    if len(centres) == 1:
        return centres + np.array([-0.5, 0.5])
    middle = (centres[1:] + centres[:-1]) / 2
    return np.concatenate([[2 * centres[0] - middle[0]], middle, [2 * centres[-1] - middle[-1]]])


def grid_winner(grid: pd.DataFrame) -> pd.Series:
    """The row of a constant-action grid that :func:`reacher.learning.evaluation.best_constant_action`
    picks: the highest success rate, then the fewest mean steps."""
    return grid.sort_values(["success_rate", "mean_steps"], ascending=[False, True], kind="stable").iloc[0]


def constant_action_grid(grid: pd.DataFrame, episodes: int, tables_best: tuple[float, float] | None = None) -> Figure:
    """Success rate of every constant action of a grid search (``grid``: ``shoulder``, ``elbow``,
    ``success_rate``, ``mean_steps``, as :func:`~reacher.learning.evaluation.best_constant_action`
    returns it), each cell centred on its action. The search's winner (its rule: highest success,
    then fewest mean steps) is a red star; ``tables_best``, the best constant action of the success
    tables (the ``reference_constant`` record's, a search of its own on other episodes), a magenta
    diamond where it is another action, with its success in this grid. Both open, so that their
    cells' colour shows."""
    heat = grid.pivot(index="elbow", columns="shoulder", values="success_rate").sort_index().sort_index(axis=1)
    shoulders, elbows = heat.columns.to_numpy(dtype=float), heat.index.to_numpy(dtype=float)
    figure, ax = plt.subplots(figsize=(6.2, 5.0))
    image = ax.pcolormesh(_cell_edges(shoulders), _cell_edges(elbows), heat.to_numpy(), cmap="viridis", vmin=0, vmax=1)
    winner = grid_winner(grid)
    ax.plot(winner["shoulder"], winner["elbow"], "*", markersize=15, mfc="none", mec="red", mew=1.6, ls="",
            label=f"this search's best ({winner['shoulder']:.2f}, {winner['elbow']:.2f}): "
                  f"{winner['success_rate']:.0%}, {winner['mean_steps']:.0f} mean steps")
    if tables_best is not None:
        same = np.allclose(tables_best, (winner["shoulder"], winner["elbow"]), atol=1e-6)
        if same:
            ax.lines[-1].set_label(ax.lines[-1].get_label() + "\n(the success tables' best constant action too)")
        else:
            near = grid.iloc[((grid["shoulder"] - tables_best[0]) ** 2
                              + (grid["elbow"] - tables_best[1]) ** 2).argmin()]
            ax.plot(*tables_best, "D", mfc="none", mec="magenta", mew=1.6, markersize=9, ls="",
                    label=f"the success tables' best constant action ({tables_best[0]:.2f}, {tables_best[1]:.2f}),\n"
                          f"its own search on other episodes; here {near['success_rate']:.0%}, "
                          f"{near['mean_steps']:.0f} mean steps")
    ticks = np.linspace(-1, 1, 5)
    ax.set_xticks(ticks)
    ax.set_yticks(ticks)
    ax.set_xlabel("shoulder action")
    ax.set_ylabel("elbow action")
    ax.set_aspect("equal")
    ax.set_title(f"constant actions: {len(shoulders)} × {len(elbows)} grid, {episodes} episodes each", fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), fontsize=8, frameon=False)
    figure.colorbar(image, label=f"success rate ({episodes} episodes per action)")
    figure.tight_layout()
    return figure
