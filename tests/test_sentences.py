"""The notebooks' computed sentences and the MuJoCo check's table, on the committed records."""

from __future__ import annotations

import re

import pandas as pd
import pytest

from reacher.experiments import EXPERIMENTS, run_experiments
from reacher.profiles import get_profile
from reacher.reporting import thesis
from reacher.reporting.sentences import (
    ablation_sentence, describe_row, ordering_sentence, reach_sentence, verdict_sentence,
)
from reacher.reporting.success import (
    CONSTANT_LABEL, RANDOM_LABEL, REFERENCES, SAME_EPISODES_COLUMN, mujoco_check_table, reach_verdicts, success_table,
)
from reacher.reporting.tables import ablation_summary, diagnosed_runs

VARIANTS = ["physical_ddpg", "physical_distributed_ddpg", "physical_async_ddpg"]
ORDER = ["asynchronous DDPG", "distributed DDPG", "DDPG baseline"]


@pytest.fixture(scope="module")
def full_table() -> pd.DataFrame:
    """The full profile's 6.1 table from its committed records, the first 3 runs of each variant
    (each test's corners are replayed: about a second a test), computing no run."""
    full = get_profile("full")
    records = run_experiments([*VARIANTS, *REFERENCES], full, core_hours=0, progress=False)
    return success_table({name: records[name][:3] for name in VARIANTS}, {name: records[name] for name in REFERENCES},
                         full, thesis.PHYSICAL_STATES)


def test_a_described_row_gives_the_tables_numbers_and_says_what_it_lacks(full_table):
    rows = full_table.set_index("experiment")
    row = rows.loc["distributed DDPG"]
    text = describe_row("distributed DDPG", row, corners=[(1.0, 1.0), None])
    assert text.startswith(f"distributed DDPG {row['mean']:.1f} % ({row['interval']} {row['low']:.1f}–")
    assert f"n = {row['n']}" in text and f"{row['mean steps']:.0f} mean steps" in text
    assert f"{row['runs at a corner']} runs at a corner: (1, 1)" in text
    assert text.endswith(f"; verdict: {row['verdict']})")
    assert describe_row("x", pd.Series({"n": 0})) == "x: no runs yet"
    single = row.copy()
    single["n"] = 1
    assert "one run, no interval" in describe_row("x", single)


def test_the_ordering_sentence_judges_the_means_and_names_the_rows_that_reach(full_table):
    rows = full_table.set_index("experiment")
    text = ordering_sentence(full_table, ORDER)
    means = [rows.loc[label, "mean"] for label in ORDER]
    holds = means[0] > means[1] > means[2]
    assert f"The thesis' ordering {'holds' if holds else 'does not hold'} in the means" in text
    reach = [label for label in ORDER if rows.loc[label, "mean steps"] < rows.loc[label, SAME_EPISODES_COLUMN]]
    assert text.endswith(": " + (", ".join(reach) or "none") + ".")
    for label in ORDER:
        assert f"{label} {rows.loc[label, 'mean']:.1f} %" in text
    # a row without runs: the ordering is not judged
    without = full_table.assign(n=[0 if label == "DDPG baseline" else n
                                   for label, n in zip(full_table["experiment"], full_table["n"], strict=True)])
    text = ordering_sentence(without, ORDER)
    assert "No runs yet of DDPG baseline: the thesis' ordering cannot be judged" in text
    assert "ordering holds" not in text and "does not hold" not in text


def test_the_reach_sentence_sorts_rows_by_the_tables_reach_verdict_and_counts_missing_runs(full_table):
    table = reach_verdicts(full_table)
    rows = table.set_index("experiment")
    planned = {label: 3 if label == "DDPG baseline" else 15 for label in ORDER}
    text = reach_sentence(table, planned, "full")
    reach_part = re.search(r"\*\*reach\*\*: (.*?); \*\*do not reach\*\*", text).group(1)
    for label in ORDER:
        if rows.loc[label, "reaches"] == "reaches":
            assert label in reach_part
        else:
            assert label not in reach_part
        n = int(rows.loc[label, "n"])
        assert (f"{label} on {n} of its {planned[label]} runs so far" in text) == (n < planned[label])
    assert f"best constant action's {rows.loc[CONSTANT_LABEL, 'mean steps']:.0f} mean steps" in text


def test_the_verdict_sentence_starts_from_the_reference_levels(full_table):
    rows = full_table.set_index("experiment")
    text = verdict_sentence(full_table, ["DDPG baseline", "DDPG baseline"])
    assert text.startswith(f"Random policy {rows.loc[RANDOM_LABEL, 'mean']:.1f} %, best constant action "
                           f"{rows.loc[CONSTANT_LABEL, 'mean']:.1f} %")
    assert text.count("DDPG baseline") == 1  # each row once


def test_the_ablation_sentence_counts_the_parallel_runs_at_a_corner():
    quick = get_profile("quick")
    names = [name for name, e in EXPERIMENTS.items() if e.budget == "ablation"]
    runs = diagnosed_runs(run_experiments(names, quick, core_hours=0, progress=False))
    ablation = ablation_summary(runs)
    references = {"corner (+1, +1)": 681.0, "corner (+1, −1)": 390.0, "best constant action": 366.0}
    text = ablation_sentence(ablation, runs, references, EXPERIMENTS["ablation_ddpg_critic_alone"].label, "quick")
    parallel = runs[runs["variant"] != "ddpg"]
    assert f"{int(parallel['at corner'].sum())} of {len(parallel)} runs end at a corner" in text
    assert f"{int((parallel['mean_steps'] < 340).sum())} end 50 steps or more below" in text
    assert f"(`quick` records: {len(runs)} runs)" in text


def test_the_mujoco_check_table_averages_each_implementations_runs():
    quick = get_profile("quick")
    checks = {"mujoco_reacher_ddpg": "our DDPG baseline", "mujoco_reacher_sb3_td3": "TD3 (Stable-Baselines3)"}
    records = run_experiments(list(checks), quick, core_hours=0, progress=False, device="cpu")
    table, per_run = mujoco_check_table(records, checks, random_return=-42.5)
    ours = [r.tests[0].mean_return for r in records["mujoco_reacher_ddpg"]]
    row = table[table["source"].str.startswith("our DDPG baseline")].iloc[0]
    assert row["return"] == pytest.approx(sum(ours) / len(ours))
    assert f"({len(ours)} run" in row["source"]
    assert table.loc[table["source"] == "uniformly random policy", "return"].item() == -42.5
    assert len(table) == 3 + len(thesis.PUBLISHED_MUJOCO_REACHER)
    assert per_run.startswith("Per run: our DDPG baseline: " + ", ".join(f"{r:.2f}" for r in ours))


def test_the_curve_sentences_count_constant_actors_over_the_diagnosed_runs_and_name_the_rest():
    """Crafted rows: a learner whose runs are partly diagnosed says how many are not, one whose
    first reach is in its curve gives that step, and the thesis' runs without diagnostics say so."""
    import pandas as pd

    from reacher.experiments import RunRecord
    from reacher.reporting.curves import first_reach, reach_sentences, saturation_sentence
    from reacher.reporting.success import CONSTANT_COLUMN

    table = pd.DataFrame([
        {"experiment": "A", "n": 3, "verdict": "x", "mean steps": 420.0, CONSTANT_COLUMN: "1 of 2 diagnosed (1 not)",
         "reaches": "does not reach"},
        {"experiment": "B", "n": 1, "verdict": "x", "mean steps": 90.0, CONSTANT_COLUMN: "not diagnosed",
         "reaches": "reaches"},
        {"experiment": "ref", "n": 5, "verdict": "reference", "mean steps": 366.0, CONSTANT_COLUMN: "", "reaches": ""}])
    curves = pd.DataFrame({"label": ["B", "B"], "run": [0, 0], "step": [1000, 2000], "direct reach": [40.0, 80.0],
                           "mean steps": [300.0, 90.0], "training wall time": [60.0, 120.0]})
    sentence = reach_sentences(table, first_reach(curves))
    assert ("A (n = 3): no learning curve; final mean steps 420, 1 of 3 runs acting as a constant "
            "(1 not diagnosed)") in sentence
    assert "B (n = 1): 1 of 1 runs reach" in sentence and "the first after 2,000 steps" in sentence
    assert "its runs not diagnosed for a constant actor; reaches" in sentence and "ref" not in sentence

    def record(run: int, final: dict | None) -> RunRecord:
        return RunRecord.from_dict({"experiment": "t", "label": "thesis row", "run": run, "seed": run, "key": "k",
                                    "profile": "smoke", "config": {}, "versions": {}, "git_commit": None,
                                    "git_dirty": None, "device": "cpu", "machine": {}, "started": 0.0,
                                    "wall_time": 1.0, "tests": [],
                                    **({"diagnostics": {"final": final}} if final else {})})

    final = {"saturated_share": 1.0, "action_spread": 0.0, "constant": True}
    empty = pd.DataFrame(columns=["label", "run", "step", "saturated share", "action spread", "constant"])
    assert saturation_sentence({"t": [record(0, final), record(1, None)]}, empty) == (
        "Final actors (means over runs): thesis row: saturated share 1.00, spread 0.000, 1 of 1 acting as a "
        "constant (1 not diagnosed).")
    assert "its records predate the diagnostics" in saturation_sentence({"t": [record(0, None)]}, empty)


def test_the_exploring_actors_late_training_episodes_are_set_beside_its_test():
    """Only the training episodes that ended in the last share of a run's steps count; a run without a
    learning record gives no row; the sentence averages an experiment's runs."""
    from reacher.experiments import RunRecord
    from reacher.reporting.curves import training_against_test, training_sentence

    def record(run: int, learning: dict | None, success: float, mean_steps: float) -> RunRecord:
        return RunRecord.from_dict({
            "experiment": "t", "label": "learner", "run": run, "seed": run, "key": "k", "profile": "smoke",
            "config": {"steps": 1000}, "versions": {}, "git_commit": None, "git_dirty": None, "device": "cpu",
            "machine": {}, "started": 0.0, "wall_time": 1.0,
            "tests": [{"test": 0, "test_seed": 7, "episodes": 10, "success_rate": success, "mean_steps": mean_steps,
                       "mean_return": 0.0}], **({"learning": learning} if learning else {})})

    # episodes ending at steps 920 and 950 fall in the last tenth of 1 000 steps; at 500 not
    learning = {"episode": [0, 1, 2], "success": [False, True, False], "return": [0.0, 1.0, 0.0],
                "length": [1000, 40, 1000], "step": [500, 920, 950]}
    table = training_against_test({"t": [record(0, learning, 0.5, 520.0), record(1, None, 0.2, 900.0)]})
    assert len(table) == 1
    row = table.iloc[0]
    assert row["training episodes"] == 2 and row["training success"] == 50.0 and row["training mean steps"] == 520.0
    assert row["test success"] == 50.0 and row["test mean steps"] == 520.0
    assert training_sentence(table) == ("In the last 10 % of each run's steps, against its final test: learner "
                                        "(1 run): 50 % of the training episodes in 520 mean steps, 50 % of the test "
                                        "episodes in 520.")
    assert training_sentence(table.iloc[0:0]) == "No run has training episodes in its last steps yet."


def test_only_success_pairs_below_the_level_are_named_significant():
    import pandas as pd

    from reacher.reporting.sentences import significant_pairs_sentence

    pairs = pd.DataFrame([
        {"measure": "success", "X": "A", "Y": "B", "permutation p": 0.012, "P(X > Y)": 0.81},
        {"measure": "success", "X": "A", "Y": "C", "permutation p": 0.05, "P(X > Y)": 0.70},  # not below 0.05
        {"measure": "direct reach", "X": "B", "Y": "C", "permutation p": 0.001, "P(X > Y)": 0.95}])
    assert significant_pairs_sentence(pairs) == ("Pairs whose success means differ at p < 0.05: A against B "
                                                 "(p = 0.012, P(X > Y) = 0.81).")
    assert significant_pairs_sentence(pairs.iloc[1:]) == "Pairs whose success means differ at p < 0.05: none."


def test_the_ladders_sentence_names_each_rungs_budget_and_the_thesis_budget_is_priced_from_its_records():
    import pandas as pd

    from reacher.experiments import RunRecord
    from reacher.reporting.success import ladder_sentence, thesis_budget_price

    table = pd.DataFrame([
        {"experiment": "rung one", "rung": 1.0, "pretraining batches": 3000.0, "RL steps": 100_000.0,
         "target error (reach)": 0.1234, "n": 3, "mean": 41.0, "mean steps": 612.0, "reaches": "does not reach: x"},
        {"experiment": "rung two", "rung": 2.0, "pretraining batches": 10_000.0, "RL steps": 200_000.0,
         "target error (reach)": float("nan"), "n": 0, "mean": float("nan"), "mean steps": float("nan"),
         "reaches": "no runs yet"},
        {"experiment": "best constant action", "rung": float("nan"), "n": 2, "reaches": "reference"}])
    assert ladder_sentence(table) == ("rung 1 (3,000 batches, 100,000 steps): target error 0.123 of the reach, 41.0 % "
                                      "success and 612 mean steps over 3 runs, does not reach: x; rung 2 (10,000 "
                                      "batches, 200,000 steps): no runs yet.")

    def record(config: dict, seconds: float) -> RunRecord:
        return RunRecord.from_dict({"experiment": "t", "label": "t", "run": 0, "seed": 0, "key": "k",
                                    "profile": "quick", "config": config, "versions": {}, "git_commit": None,
                                    "git_dirty": None, "device": "cpu", "machine": {}, "started": 0.0,
                                    "wall_time": seconds, "tests": [], "training_wall_time": seconds})

    # 0.1 s a batch and 2 ms a step: the thesis' 100 000 batches in 2.8 h, its 1.6 M steps in 0.9 h
    pretrained = {"p": [record({"batches": 3000}, 300.0)]}
    learnt = {"l": [record({"steps": 100_000}, 200.0), record({"steps": 200_000}, 400.0)]}
    assert thesis_budget_price(pretrained, learnt) == (
        "At the ladder's measured costs (medians: 100 ms a batch, 2.0 ms a step) the thesis' 100,000 batches would "
        "take 2.8 core-hours a model and its 1,600,000 steps 0.9 a run.")
    assert thesis_budget_price({}, learnt) == "The thesis' budget is priced once the ladder has records."
