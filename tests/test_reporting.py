"""What the notebooks display and the package computes for them: the renderer agreement and the
wall-time table (notebooks 01 and 04)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from reacher.experiments import RunRecord, TestResult
from reacher.experiments.environment_checks import renderer_agreement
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


def crafted(label: str = "crafted", run: int = 0, seed: int = 0, config: dict | None = None,
            tests: list[TestResult] | None = None, **fields) -> RunRecord:
    """A record made up for a test: only the fields it sets mean anything."""
    return RunRecord(experiment="crafted", label=label, run=run, seed=seed, key="0000000000", profile="smoke",
                     config=config or {}, versions={}, git_commit=None, git_dirty=None, device="cpu", machine={},
                     started=0.0, wall_time=0.0, tests=tests or [], **fields)


def record(wall: float, steps: int, workers: int | None = None, schedule: str | None = None) -> RunRecord:
    config = {"steps": steps, "hyperparameters": {} if schedule is None else {"schedule": schedule}}
    if workers:
        config["workers"] = workers
    return crafted(config=config, training_wall_time=wall)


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
    assert (table.loc["distributed DDPG", "schedule"] == "lockstep"
            and table.loc["asynchronous DDPG", "schedule"] == "processes")
    assert (table.loc["asynchronous DDPG", "thesis speed-up"] == "> 5"
            and pd.isna(table.loc["asynchronous DDPG", "SD (s)"]))


def test_a_rows_verdict_names_the_reference_level_before_the_thesis():
    """Crafted rows of every kind: a corner's or the random policy's level, or mean steps at or
    above the best constant action's, outrank a comparison with the thesis; a row with some corner
    or constant runs says how many before anything else, so it never reads a plain "above"; one run
    has no interval, no run is no verdict."""
    from reacher.reporting.success import CONSTANT_COLUMN, verdict

    random, corners, best = (8.0, 5.4, 10.8), [37.2, 20.4], 366.0

    def row(n: int, mean: float, low: float, high: float, at_corner: int, steps: float = 200.0,
            constant: int | None = 0) -> dict:
        return {"n": n, "mean": mean, "low": low, "high": high, "runs at a corner": f"{at_corner} of {n}",
                "mean steps": steps, CONSTANT_COLUMN: "not diagnosed" if constant is None else f"{constant} of {n}"}

    assert verdict(row(5, 38.4, 30.2, 47.2, 1), random, corners, 74.67, best) == (
        "1 of 5 runs at a corner; at a corner's level")
    assert verdict(row(3, 11.7, 10.0, 13.0, 0), random, corners, 9.17, best) == "at the random policy's level"
    assert verdict(row(5, 73.4, 53.8, 85.4, 1), random, corners, 49.4, best) == (
        "1 of 5 runs at a corner; above every corner's level; above the thesis'")
    assert verdict(row(5, 64.0, 40.8, 87.2, 2, steps=403.0), random, corners, 74.67, best) == (
        "2 of 5 runs at a corner; no better than the best constant action (mean steps 403 ≥ 366)")
    assert verdict(row(6, 45.0, 40.0, 50.0, 0, steps=538.0, constant=None), random, corners, 30.0, best) == (
        "no better than the best constant action (mean steps 538 ≥ 366)")
    assert verdict(row(5, 90.0, 85.0, 95.0, 0, steps=150.0), random, corners, 49.4, best) == (
        "above every corner's level; above the thesis'")
    assert verdict(row(5, 90.0, 85.0, 95.0, 0, steps=150.0, constant=2), random, corners, 49.4, best) == (
        "2 of 5 runs acting as a constant; above every corner's level; above the thesis'")
    assert verdict(row(3, 93.0, 92.0, 94.0, 0, constant=3), random, corners, 49.4, best) == (
        "every run acts as a constant")
    # a count over the diagnosed runs only says so, and never reads as every run
    partial = {**row(10, 90.0, 85.0, 95.0, 0, steps=150.0), CONSTANT_COLUMN: "2 of 2 diagnosed (8 not)"}
    assert verdict(partial, random, corners, 49.4, best) == (
        "2 of 10 runs acting as a constant (8 not diagnosed); above every corner's level; above the thesis'")
    assert verdict(row(3, 60.0, 50.0, 70.0, 0), random, corners, 60.0) == (
        "above every corner's level; the interval holds the thesis' mean")
    assert verdict(row(3, 28.0, 25.0, 30.0, 0), random, corners, None) == "between the corners' levels"
    assert verdict(row(3, 15.0, 14.0, 16.0, 0), random, corners, None) == "below every corner's level"
    assert verdict(row(1, 35.0, float("nan"), float("nan"), 1), random, corners, 87.0) == (
        "one run, no interval: its actor is a corner's constant action (35 % against the thesis' 87 %)")
    assert verdict(row(1, 60.0, float("nan"), float("nan"), 0), random, corners, 87.0) == (
        "one run, no interval: above every corner's level; 60 % against the thesis' 87 %")
    assert verdict(row(4, 37.0, 35.0, 39.0, 4), random, corners, 74.67) == "every run at a corner"
    # the best constant action on the row's own test episodes outranks the reference row's level
    from reacher.reporting.success import SAME_EPISODES_COLUMN
    own = {**row(5, 90.0, 85.0, 95.0, 0, steps=350.0), SAME_EPISODES_COLUMN: 342.8}
    assert verdict(own, random, corners, 49.4, best) == "no better than the best constant action (mean steps 350 ≥ 343)"
    assert verdict({"n": 0}, random, corners, 50.0) == "no runs yet"


def test_the_interval_is_named_for_what_it_is():
    from reacher.reporting.success import interval

    kind, low, high = interval(np.array([42.0]))
    assert kind == "none (n = 1)" and np.isnan(low) and np.isnan(high)
    assert interval(np.array([20.0, 50.0, 80.0])) == ("range (n < 5)", 20.0, 80.0)
    kind, low, high = interval(np.array([20.0, 50.0, 80.0, 30.0, 70.0]))
    assert kind == "bootstrap 95 %" and 20.0 < low < 50.0 < high < 80.0


def test_marked_scores_find_corner_runs_by_score_and_say_where_the_direct_reach_is_not_recorded():
    """Real planar episodes: a corner's constant action is found as that corner and reaches
    directly nowhere, the Jacobian controller is no corner and reaches directly on every counted
    episode, and a record without per-episode steps has no direct reach ("not recorded")."""
    from reacher.learning.evaluation import episode_outcomes
    from reacher.learning.policies import ConstantPolicy, JacobianPolicy
    from reacher.reporting.success import NOT_RECORDED, marked_scores, raw_scores_table, score_summary

    def run(label: str, policy, seed: int, keep_steps: bool = True, constant: bool | None = None) -> RunRecord:
        steps, successes = episode_outcomes(policy, 40, seed)
        test = TestResult(test=0, test_seed=seed, episodes=40, success_rate=float(successes.mean()),
                          mean_steps=float(steps.mean()), mean_return=0.0,
                          episode_steps=steps.tolist() if keep_steps else None,
                          episode_successes=successes.tolist() if keep_steps else None)
        return crafted(label, seed, seed, {"env_id": "reacher/PlanarReacher-v0"}, [test],
                       diagnostics=None if constant is None else {"final": {"constant": constant}})

    records = {"spin": [run("spin", ConstantPolicy((1.0, -1.0)), 0, constant=True),
                        run("spin", JacobianPolicy(), 1, constant=False)],
               "reach": [run("reach", JacobianPolicy(), 2, constant=False)],
               "old": [run("old", JacobianPolicy(), 3, keep_steps=False)],  # "old" predates the diagnostics
               "mixed": [run("mixed", ConstantPolicy((1.0, -1.0)), 4, constant=True),
                         run("mixed", JacobianPolicy(), 5)]}
    scores = marked_scores(records)
    assert list(scores["corner"]) == ["corner (+1, -1)", "", "", "", "corner (+1, -1)", ""]
    assert scores.loc[0, "direct reach"] == 0.0 and scores.loc[2, "direct reach"] == 100.0
    table = score_summary(scores).set_index("experiment")
    assert table.loc["spin", "runs at a corner"] == "1 of 2" and table.loc["reach", "runs at a corner"] == "0 of 1"
    assert (table.loc["spin", "runs acting as a constant"] == "1 of 2"
            and table.loc["reach", "runs acting as a constant"] == "0 of 1")
    assert table.loc["old", "runs acting as a constant"] == "not diagnosed"
    assert table.loc["mixed", "runs acting as a constant"] == "1 of 1 diagnosed (1 not)"
    assert table.loc["reach", "direct reach"] == 100.0 and table.loc["old", "direct reach"] == NOT_RECORDED
    assert table.loc["spin", "direct reach"] == pytest.approx(50.0)
    raw = raw_scores_table(scores).set_index("experiment")
    assert raw.iloc[0, 0].split(", ")[0].endswith("*") and not raw.iloc[0, 0].split(", ")[1].endswith("*")


def test_a_declared_row_without_runs_says_so_and_a_partial_one_counts_its_runs():
    from reacher.profiles import get_profile
    from reacher.reporting import thesis
    from reacher.reporting.success import our_protocol, success_table

    smoke = get_profile("smoke")
    table = success_table({"physical_ddpg": []}, {}, smoke, thesis.PHYSICAL_STATES).set_index("experiment")
    row = table.loc["DDPG baseline"]
    assert (row["n"], row["verdict"], row["thesis mean"]) == (0, "no runs yet", 49.40)
    assert (row["protocol"] == our_protocol("physical_ddpg", smoke)
            and row["protocol"].startswith(f"{smoke.physical_runs} runs ×"))
    assert our_protocol("physical_ddpg", smoke, done=1).startswith(f"1 of {smoke.physical_runs} runs done: ")


def test_the_statistics_of_the_field_on_scores_worked_by_hand(monkeypatch):
    from reacher.reporting import tables
    from reacher.reporting.statistics import (
        bootstrap, iqm, performance_profile, probability_of_improvement, student_t_quantile, t_interval,
    )

    assert student_t_quantile(0.975, 4) == pytest.approx(2.7764, abs=1e-3)  # the t table's values
    assert student_t_quantile(0.975, 14) == pytest.approx(2.1448, abs=1e-3)
    low, high = t_interval([30, 35, 88, 87, 80])  # mean 64, SD √839.5 = 28.97: 64 ± 2.7764 · 28.97 / √5
    assert (low, high) == pytest.approx((64 - 35.98, 64 + 35.98), abs=0.02)
    assert iqm([0, 1, 2, 3, 4, 5, 6, 100]) == pytest.approx(3.5)  # the lowest and highest two dropped
    assert probability_of_improvement([1, 2, 3], [2, 2, 2]) == pytest.approx(0.5)
    assert probability_of_improvement([5, 6], [1, 2]) == 1.0
    assert bootstrap([7, 7, 7, 7]) == (7.0, 7.0)
    low, high = bootstrap([0, 10, 20, 30, 40, 50, 60, 70], statistic="mean")
    assert 10 < low < 35 < high < 60
    np.testing.assert_allclose(performance_profile([10, 50, 90], [0, 10, 50, 95]), [1, 2 / 3, 1 / 3, 0])
    a, b = [93, 92, 94, 90, 95], [30, 35, 88, 87, 80]
    exact = tables.permutation_p_value(a, b)
    monkeypatch.setattr(tables, "EXACT_SPLITS", 100)  # C(10, 5) = 252 splits: drawn instead of enumerated
    assert tables.permutation_p_value(a, b) == pytest.approx(exact, abs=0.02)


def test_the_time_to_reach_table_takes_medians_of_the_seeds_that_reached_and_says_who_did_not():
    """Medians and ranges over the seeds that reached; a learner none of whose seeds reached has no
    median and gives its best check; the ratio is the baseline's median over the row's."""
    from reacher.reporting.time_to_reach import time_to_reach_figure, time_to_reach_summary, time_to_reach_table

    def row(learner, seed, seconds, steps, best=None):
        best = best or {"steps": steps, "success_rate": 0.95, "mean_steps": 120.0, "direct_reach": 0.8}
        return {"learner": learner, "seed": seed, "reached": seconds is not None, "seconds": seconds, "steps": steps,
                "cap_seconds": 600.0, "best": best}
    benchmark = {"machine": {"platform": "Linux-6.1-x86_64", "cpu_count": 2, "torch": "2.13.0"}, "rows": [
        row("ddpg", 0, 400.0, 300_000), row("ddpg", 1, 200.0, 100_000), row("ddpg", 2, 300.0, 200_000),
        row("vectorised_ddpg", 0, 20.0, 600_000), row("vectorised_ddpg", 1, 40.0, 900_000),
        row("sb3_td3", 0, None, None,
            {"steps": 50_000, "success_rate": 0.46, "mean_steps": 570.0, "direct_reach": 0.3})]}
    table = time_to_reach_table(benchmark).set_index("learner")
    baseline, vectorised, td3 = (table.loc[name] for name in
                                 ("DDPG baseline", "vectorised DDPG (32 arms, one learner)", "TD3 (Stable-Baselines3)"))
    assert (baseline["reached"] == "3 of 3" and baseline["median seconds"] == 300.0
            and baseline["seconds (range)"] == "200–400")
    assert vectorised["median seconds"] == 30.0 and vectorised["× faster than DDPG baseline"] == 10.0
    assert td3["reached"] == "0 of 1" and td3["median seconds"] is None or np.isnan(td3["median seconds"])
    assert "0.46, 570, 0.30 at 50 000" in td3["best of the others (success, mean steps, direct reach)"]
    assert len(time_to_reach_figure(benchmark).axes[0].get_yticklabels()) == 3
    benchmark["criterion"] = {"direct_reach": 0.7, "mean_steps": 150.0, "test_episodes": 100}
    lines = time_to_reach_summary(benchmark, time_to_reach_table(benchmark)).splitlines()
    assert lines[0] == ("Measured on Linux-6.1-x86_64 (2 cores, torch 2.13.0), one core each; criterion: direct reach "
                        "≥ 70% and mean steps ≤ 150 on 100 test episodes.")
    assert lines[1].startswith("- vectorised DDPG (32 arms, one learner): 2 of 2 seeds reached, median 30 CPU s "
                               "(20–40 s)")
    assert lines[2].startswith("- DDPG baseline: 3 of 3 seeds reached, median 300 CPU s")  # fastest first
    assert lines[3].startswith("- TD3 (Stable-Baselines3): no seed reached within 600 CPU s")
    assert lines[4] == ("The vectorised learner's median is 10.0× shorter than DDPG baseline's (medians of the seeds "
                        "that reached).")


def test_the_readmes_results_block_is_what_the_committed_tables_give():
    """The README states no result the tables do not hold: its block between the markers is exactly
    what :func:`reacher.reporting.readme.results_block` builds from the committed tables (edit a
    table, or the block, and this fails until ``python -m reacher.reporting.readme`` is run)."""
    from reacher import paths
    from reacher.reporting.readme import BEGIN, END, readme_with_block, results_block

    readme = (paths.ROOT / "README.md").read_text()
    block = readme[readme.index(BEGIN):readme.index(END) + len(END)]
    assert block == results_block()
    assert "| distributed DDPG |" in block  # the full 6.1 table is committed, so its rows are there
    with pytest.raises(ValueError, match="no results block"):
        readme_with_block("# a README without markers", block)


def test_the_readmes_pixel_sentence_names_the_best_row_and_judges_its_mean_by_the_bar():
    """The row with the fewest mean steps among those with runs is named, with its best constant;
    a mean that misses either half of the bar is said to miss it."""
    from reacher.reporting.readme import pixel_learner_sentence

    column = "best constant's mean steps (same episodes)"
    frame = pd.DataFrame([
        {"experiment": "none yet", "n": 0, "mean": np.nan, "direct reach": np.nan, "mean steps": np.nan,
         column: np.nan},
        {"experiment": "near", "n": 1, "mean": 70.0, "direct reach": 67.9, "mean steps": 328.8, column: 430.7},
        {"experiment": "far", "n": 2, "mean": 56.5, "direct reach": 50.8, "mean steps": 467.5, column: 401.5},
        {"experiment": "Jacobian controller", "n": 5, "mean": 100.0, "direct reach": 100.0, "mean steps": 58.7,
         column: 390.0}])
    frame["verdict"] = ["no runs yet", "one run", "no better than the best constant action", "reference"]
    sentence = pixel_learner_sentence(frame, "t.csv")
    assert "near, 1 run, 70.0 % success, direct reach 67.9 %, 329 mean steps" in sentence
    assert "(the best constant action 431 on the same episodes)" in sentence and "misses" in sentence
    frame.loc[1, ["direct reach", "mean steps"]] = [75.0, 150.0]
    assert "its mean meets" in pixel_learner_sentence(frame, "t.csv")
    frame.loc[1, "direct reach"] = 69.0  # steps under the bar, direct reach not
    assert "misses" in pixel_learner_sentence(frame, "t.csv")
    assert "No learner" in pixel_learner_sentence(frame.iloc[[0, 3]], "t.csv")


def test_a_measured_table_is_read_as_committed_unless_remeasured(tmp_path, monkeypatch):
    """A machine-dependent table is measured once and saved with its machine; after that a plain run
    reads it and leaves the file's bytes as they were; ``remeasure`` measures it anew."""
    from reacher.reporting.tables import measured_table

    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    calls = []

    def measure():
        calls.append(1)
        return pd.DataFrame({"what": ["a", "b"], "steps/s": [100.0 * len(calls), 3.5]})

    first = measured_table("someThroughput", "quick", measure)
    csv = tmp_path / "results" / "quick" / "tables" / "someThroughput.csv"
    written = csv.read_bytes()
    assert len(calls) == 1 and "cores" in first["measured on"].iloc[0]
    again = measured_table("someThroughput", "quick", measure)
    assert len(calls) == 1 and csv.read_bytes() == written and again["steps/s"].tolist() == [100.0, 3.5]
    anew = measured_table("someThroughput", "quick", measure, remeasure=True)
    assert len(calls) == 2 and anew["steps/s"].iloc[0] == 200.0 and csv.read_bytes() != written
