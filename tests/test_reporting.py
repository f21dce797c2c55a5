"""What the notebooks display and the package computes for them: the renderer agreement and the
wall-time table (notebooks 01 and 04)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from reacher.reporting.environments import renderer_agreement
from reacher.reporting.tables import wall_time_table


def test_renderer_agreement_measures_both_renderers_on_the_same_states():
    table, reference, fast = renderer_agreement(30, seed=0)
    assert list(table["background noise"]) == [False, True] and (table["states"] == 30).all()
    assert (table["IoU min"] >= 0.9).all() and (table["IoU mean"] <= 1.0).all()
    assert reference.shape == fast.shape == (30, 64, 64)
    # the noisy frames come back, drawn by both
    assert ((reference > 127) & (fast > 127)).sum() > 0
    # a different seed draws other states
    assert not np.array_equal(renderer_agreement(3, seed=1)[1], reference[:3])


def record(wall: float, steps: int, workers: int | None = None, schedule: str | None = None) -> dict:
    config = {"steps": steps, "hyperparameters": {} if schedule is None else {"schedule": schedule}}
    if workers:
        config["workers"] = workers
    return {"training_wall_time": wall, "config": config}


def test_wall_time_table_says_each_rows_cores_and_speed_up_over_the_baseline():
    records = {"physical_ddpg": [record(100.0, 1000), record(120.0, 1000)],
               "physical_async_ddpg": [record(20.0, 1000, 16)],
               "physical_distributed_ddpg": [record(50.0, 1000, 16, "lockstep")],
               "physical_inverse_model": []}
    labels = {"physical_ddpg": "DDPG baseline", "physical_async_ddpg": "asynchronous DDPG",
              "physical_distributed_ddpg": "distributed DDPG", "physical_inverse_model": "inverse model"}
    table = wall_time_table(records, labels, side_by_side=2).set_index("experiment")
    assert list(table.index) == ["DDPG baseline", "asynchronous DDPG", "distributed DDPG"]  # no runs: no row
    assert table.loc["DDPG baseline", "wall time per run (s)"] == 110.0
    assert table.loc["DDPG baseline", "SD (s)"] == pytest.approx(np.std([100, 120], ddof=1))
    assert table.loc["asynchronous DDPG", "speed-up over the baseline"] == pytest.approx(5.5)
    assert table.loc["asynchronous DDPG", "cores used"] == 2 and table.loc["distributed DDPG", "cores used"] == 1
    assert table.loc["distributed DDPG", "schedule"] == "lockstep" and table.loc["asynchronous DDPG", "schedule"] == "processes"
    assert table.loc["asynchronous DDPG", "thesis speed-up"] == "> 5" and pd.isna(table.loc["asynchronous DDPG", "SD (s)"])
