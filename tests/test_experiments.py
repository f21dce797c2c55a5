"""The experiment runner: cached, atomic, resumable runs; failures that lose nothing; the tables."""

import dataclasses
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from reacher import paths

from reacher.reporting import thesis
from reacher.envs.kinematics import STEP_ANGLE, forward_kinematics
from reacher.learning.evaluation import evaluate_policy
from reacher.experiments import (
    EXPERIMENTS, Experiment, ExperimentError, RunRecord, TestResult, load_records, protocol_cost, read_record,
    run_experiments, run_specs, scores_table,
)
from reacher.learning.inverse_model import InverseModelPolicy, collect_random_transitions, train_inverse_model
from reacher.learning.policies import RandomPolicy
from reacher.learning.algorithms.diagnostics import policy_diagnostics, probe_states
from reacher.profiles import ADDED_HYPERPARAMETERS, Hyperparameters, get_profile
from reacher.learning.training import evaluate_actor, train
from reacher.reporting.success import score_summary
from reacher.reporting.tables import bootstrap_interval

pytestmark = pytest.mark.usefixtures("no_orphans")
SMOKE = get_profile("smoke")


@pytest.fixture
def output(tmp_path, monkeypatch):
    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    return tmp_path


def finished(names):
    """{record path: (mtime_ns, started)} of every finished run of ``names`` at smoke."""
    found = {}
    for name in names:
        for spec in run_specs(name, SMOKE):
            path = spec.path()
            if path.exists():
                found[path] = (path.stat().st_mtime_ns, read_record(path).started)
    return found


def test_an_interrupted_sweep_resumes_without_rerunning_finished_runs(output):
    names = ["reference_jacobian", "reference_random", "physical_inverse_model", "physical_ddpg"]
    total = sum(len(run_specs(name, SMOKE)) for name in names)
    sweep = subprocess.Popen([sys.executable, "-m", "reacher.experiments", "run", *names, "--profile", "smoke",
                              "--processes", "1"], env={**os.environ, "REACHER_OUTPUT": str(output)},
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while len(finished(names)) < 2 and time.monotonic() < deadline and sweep.poll() is None:
        time.sleep(0.05)
    os.killpg(sweep.pid, signal.SIGKILL)  # the sweep and its pool, mid-way
    sweep.wait()
    before = finished(names)
    assert 2 <= len(before) < total, f"{len(before)} of {total} runs finished when the sweep was killed"
    for path in before:  # whole records only: atomic writes
        assert read_record(path).tests

    records = run_experiments(names, "smoke", processes=2, progress=False)

    after = finished(names)
    assert len(after) == total == sum(map(len, records.values()))
    for path, stamp in before.items():
        assert after[path] == stamp, f"{path.name} was computed again"
    assert not list(output.glob("results/smoke/*/.*.tmp")), "a temporary file was left"


def test_the_listing_counts_the_records_and_says_how_far_each_run_to_resume_got(output):
    """``python -m reacher.experiments list``: per experiment the records found of those expected
    and, for a run without a record, the steps its checkpoint holds (where a sweep resumes it)."""
    run_experiments("reference_random", "smoke", processes=1, progress=False)
    first = run_specs("physical_ddpg", SMOKE)[0]
    config = first.config
    # what an interrupted run leaves: its own checkpoint, part of the way
    train(config["method"], config["env_id"], steps=600, seed=first.seed, device="cpu", progress=False,
          checkpoint=first.checkpoint(), **config["hyperparameters"])
    listing = subprocess.run([sys.executable, "-m", "reacher.experiments", "list", "--profile", "smoke"],
                             env={**os.environ, "REACHER_OUTPUT": str(output)}, capture_output=True, text=True,
                             check=True).stdout
    lines = {line.split()[0]: line for line in listing.splitlines()}
    assert list(lines) == list(EXPERIMENTS)
    assert lines["reference_random"].endswith(" 1/1")
    runs = len(run_specs("physical_ddpg", SMOKE))
    assert lines["physical_ddpg"].endswith(f" 0/{runs}; 1 to resume: 600 of {config['steps']:,} steps")
    assert lines["physical_async_ddpg"].endswith(f" 0/{len(run_specs('physical_async_ddpg', SMOKE))}")


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl_c", "sigterm"])
def test_ctrl_c_or_sigterm_stops_the_sweep_and_its_processes(output, stop):
    """SIGINT as Ctrl-C or `kill -INT` sends it, SIGTERM as `kill` does: either stops the pool's runs,
    also in a sweep started as a script's background job, with SIGINT ignored (before SIGTERM was
    handled, a killed sweep's pool process went on with its run and the next; before SIGINT's handler
    was set, such a sweep ignored `kill -INT`)."""
    import psutil

    sweep = subprocess.Popen([sys.executable, "-m", "reacher.experiments", "run", "physical_distributed_ddpg",
                              "--profile", "smoke", "--set", "physical_steps=200000", "--set", "physical_runs=1",
                              "--set", 'parallel_schedule="processes"'],  # smoke's own is lockstep: no workers
                             env={**os.environ, "REACHER_OUTPUT": str(output)}, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, start_new_session=True,
                             # as a script's `cmd &` starts it: SIGINT ignored
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(psutil.Process(sweep.pid).children(recursive=True)) < 4:
        time.sleep(0.1)  # the pool's process, its fork server and resource tracker, the run's workers
    time.sleep(1.0)
    os.kill(sweep.pid, stop)  # the parent only, as a Jupyter interrupt or `kill` does
    try:
        _, stderr = sweep.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(sweep.pid, signal.SIGKILL)
        sweep.communicate()
        pytest.fail(f"the sweep did not stop within 30 s of {stop.name}")
    assert sweep.returncode != 0 and b"interrupted: finished runs are kept" in stderr
    time.sleep(0.5)
    left = [p for p in psutil.process_iter(["pid", "status"])
            if _session(p) == sweep.pid and p.info["status"] != psutil.STATUS_ZOMBIE]
    assert not left, f"processes of the sweep survived: {left}"
    assert not list(output.glob("results/smoke/physical_distributed_ddpg/*.json"))


def _session(process) -> int | None:
    try:
        return os.getsid(process.pid)
    except OSError:
        return None


def test_a_profile_with_a_cost_limit_computes_only_the_runs_within_it(output, capsys):
    """Missing runs beyond ``unasked_core_hours`` are listed with their cost and the command that
    starts them, and not computed; the quick records price them (copied here: one reference run
    costs seconds, a 1.6 M-step baseline run hours); asked for by name (no limit), they run."""
    import shutil

    for name in ("reference_jacobian", "physical_ddpg"):
        shutil.copytree(paths.ROOT / "results" / "quick" / name, output / "results" / "quick" / name,
                        ignore=shutil.ignore_patterns("checkpoints"))
    limited = get_profile("smoke", unasked_core_hours=0.01, physical_steps=1_600_000)
    records = run_experiments(["reference_jacobian", "physical_ddpg", "reference_random"], limited, progress=False)
    assert len(records["reference_jacobian"]) == 1  # priced at seconds: computed
    assert records["physical_ddpg"] == [] and records["reference_random"] == []
    message = capsys.readouterr().out
    hours = (protocol_cost("quick", limited, ["physical_ddpg"]).set_index("experiment")
             .loc["physical_ddpg", "core-hours"])
    assert hours > 2  # two runs of 1.6 M steps at the quick runs' rate (about 0.009 core-seconds a step)
    assert (f"physical_ddpg: 2 runs, ≈ {hours:.1f} core-hours" in message
            and "reference_random: 1 run, cost not measured" in message)
    command = "python -m reacher.experiments run physical_ddpg reference_random --profile smoke"
    assert f"{command} --set physical_steps=1600000\n" in message  # the setting that makes their keys
    asked = run_experiments(["reference_random"], limited, progress=False, core_hours=math.inf)
    assert len(asked["reference_random"]) == 1


def test_finished_runs_are_read_not_rerun_unless_forced(output):
    first = run_experiments("reference_jacobian", "smoke", progress=False)["reference_jacobian"]
    again = run_experiments("reference_jacobian", "smoke", progress=False)["reference_jacobian"]
    assert [r.started for r in again] == [r.started for r in first]
    forced = run_experiments("reference_jacobian", "smoke", force=True, progress=False)["reference_jacobian"]
    assert forced[0].started > first[0].started
    assert forced[0].tests == first[0].tests  # same seeds, same scores
    # another protocol is another run, next to the first
    other = get_profile("smoke", test_episodes=7)
    run_experiments("reference_jacobian", other, progress=False)
    assert len(list((output / "results" / "smoke" / "reference_jacobian").glob("*.json"))) == 2
    assert load_records("reference_jacobian", other)[0].tests[0].episodes == 7


def test_each_sweep_writes_where_its_caller_says_at_the_time(tmp_path, monkeypatch):
    """The pool's processes fork from a server that keeps the environment and folder it started
    with (the first sweep of this test process, maybe another test's); each sweep's runs take the
    caller's as they are at that sweep: its ``REACHER_OUTPUT``, relative to its folder here."""
    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path / "first"))
    run_experiments("reference_jacobian", "smoke", progress=False)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("REACHER_OUTPUT", "second")
    run_experiments("reference_jacobian", "smoke", progress=False)
    for folder in ("first", "second"):
        assert len(list((tmp_path / folder / "results" / "smoke" / "reference_jacobian").glob("*.json"))) == 1


def test_a_record_holds_protocol_provenance_learning_and_scores(output):
    record = run_experiments("physical_ddpg", get_profile("smoke", physical_runs=1), progress=False)["physical_ddpg"][0]
    assert record.config["steps"] == SMOKE.physical_steps and record.seed == SMOKE.seed
    assert record.versions["torch"] and record.versions["dartpy"] and record.device == "cpu"
    assert len(record.git_commit or "") == 40 and record.wall_time > 0
    learning = pd.DataFrame(record.learning)
    assert learning["step"].is_monotonic_increasing and learning["step"].max() <= SMOKE.physical_steps
    assert len(record.tests) == 1 and record.tests[0].episodes == SMOKE.test_episodes
    assert 0.0 <= record.tests[0].success_rate <= 1.0 and 1 <= record.tests[0].mean_steps <= 1000
    assert not list((output / "results" / "smoke" / "physical_ddpg" / "checkpoints").glob("*.pt"))
    # the diagnostics early in training are those of the same training stopped there (the baseline
    # is deterministic), and the final ones are the final networks'
    diagnostics = record.diagnostics
    early = train("ddpg", steps=SMOKE.diagnostic_steps, seed=SMOKE.seed, progress=False, device="cpu")
    assert diagnostics["early"] == {"step": SMOKE.diagnostic_steps,
                                    **policy_diagnostics(early.actor, early.critic, probe_states(SMOKE.probe_states))}
    assert diagnostics["final"]["step"] == SMOKE.physical_steps and 0 <= diagnostics["final"]["sign_agreement"] <= 1


def test_a_records_scores_are_its_actors_on_its_test_seeds(output, one_thread):
    """The same training done here as the runner does it (to the diagnostic step, then on from
    that checkpoint) learns the same episodes, and its actor tested here on the record's test
    seeds scores exactly what the record holds."""
    record = run_experiments("physical_ddpg", get_profile("smoke", physical_runs=1), progress=False)["physical_ddpg"][0]
    hyperparameters = record.config["hyperparameters"]
    trained = None
    for steps in (SMOKE.diagnostic_steps, SMOKE.physical_steps):
        trained = train("ddpg", steps=steps, seed=SMOKE.seed, checkpoint=output / "same.pt", progress=False,
                        device="cpu", **hyperparameters)
    columns = ["episode", "success", "return", "length", "step"]
    assert trained.record[columns].equals(pd.DataFrame(record.learning)[columns])
    test = record.tests[0]
    evaluation = evaluate_actor(trained.actor, episodes=test.episodes, seed=test.test_seed)
    assert (evaluation.success_rate, evaluation.mean_steps, evaluation.mean_return) == \
        (test.success_rate, test.mean_steps, test.mean_return)


def test_a_runs_key_covers_every_hyperparameter():
    base = run_specs("physical_ddpg", SMOKE)[0]
    # every field, less those added since the first records while at their default (their keys stay)
    assert base.config["hyperparameters"] == {name: value
                                              for name, value in dataclasses.asdict(Hyperparameters()).items()
                                              if name not in ADDED_HYPERPARAMETERS}
    for change in (("gamma", 0.99), ("stored_action", "clipped"), ("actor_hidden", (64, 64)), ("schedule", "lockstep")):
        changed = Experiment("physical_ddpg", "DDPG baseline", "ddpg", hyperparameters=(change,))
        assert run_specs(changed, SMOKE)[0].key != base.key, change
    cell = run_specs("ablation_async_ddpg_linear", SMOKE)[0].config
    assert ((cell["workers"], cell["hyperparameters"]["workers"], cell["steps"])
            == (SMOKE.ablation_workers,) * 2 + (SMOKE.ablation_steps,))
    assert (cell["hyperparameters"]["actor_output"], cell["hyperparameters"]["ou_reset"]) == ("linear", "zero")


def test_a_failing_run_is_reported_and_the_others_are_kept(output):
    broken = Experiment("broken", "broken", "jacobian", env_id="reacher/NoSuchReacher-v0")
    with pytest.raises(ExperimentError, match=r"1 of 2 runs failed:\nbroken/seed0000-\w+\.json: .*NoSuchReacher"):
        run_experiments([broken, "reference_jacobian"], "smoke", progress=False)
    assert len(load_records("reference_jacobian", "smoke")) == 1


def test_bad_arguments_are_clear_errors(output):
    with pytest.raises(ValueError, match=r"unknown experiment 'physical_dqn'; expected one of \["):
        run_experiments("physical_dqn", "smoke")
    with pytest.raises(ValueError, match=r"processes=0; expected a positive int"):
        run_experiments("reference_random", "smoke", processes=0)
    with pytest.raises(ValueError, match="unknown profile 'huge'"):
        run_experiments("reference_random", "huge")


def test_bootstrap_interval_and_score_summary():
    assert bootstrap_interval([42.0]) == (42.0, 42.0)
    values = np.random.default_rng(0).normal(50, 10, size=200)
    low, high = bootstrap_interval(values)
    half = 1.96 * values.std(ddof=1) / np.sqrt(len(values))  # the normal interval, which it must approach
    assert low < values.mean() < high and abs((high - low) / 2 - half) < 0.15 * half
    scores = pd.DataFrame({"label": ["DDPG baseline"] * 3 + ["Jacobian controller"] * 2,
                           "success_rate": [0.2, 0.5, 0.8, 1.0, 1.0], "mean_steps": [900, 600, 300, 60, 56]})
    table = score_summary(scores, thesis.PHYSICAL_STATES, {"DDPG baseline": "3 runs"}).set_index("experiment")
    row = table.loc["DDPG baseline"]
    assert (row["n"], row["mean"], row["max"], row["min"], row["mean steps"]) == (3, 50.0, 80.0, 20.0, 600.0)
    assert (row["SD"] == pytest.approx(30.0)
            and (row["interval"], row["low"], row["high"]) == ("range (n < 5)", 20.0, 80.0))
    assert (row["thesis mean"], row["thesis SD"], row["protocol"]) == (49.40, 45.49, "3 runs")
    assert np.isnan(table.loc["Jacobian controller", "thesis mean"]) and table.loc["Jacobian controller", "SD"] == 0.0


def test_the_schedule_comparison_tests_differences_and_finds_corners_by_score():
    """Exact permutation p (the most extreme split of 5 against 5 is 2 of 252), the normal
    approximation's detectable difference, and a run scored as a corner's constant action counted
    as one, whatever its numbers say otherwise."""
    from reacher.learning.policies import ConstantPolicy
    from reacher.reporting.sentences import schedule_sentence
    from reacher.reporting.tables import detectable_difference, permutation_p_value, schedule_comparison

    assert permutation_p_value([1, 2, 3, 4, 5], [6, 7, 8, 9, 10]) == pytest.approx(2 / 252)
    assert permutation_p_value([1, 2, 3], [1, 2, 3]) == 1.0
    spread = [0.0, 10.0, 20.0, 30.0, 40.0]
    assert detectable_difference(spread, spread) == pytest.approx(2.8016 * np.std(spread, ddof=1) * np.sqrt(0.4),
                                                                  rel=1e-4)

    def record(policy, seed: int) -> RunRecord:
        evaluation = evaluate_policy(policy, episodes=50, seed=seed)
        test = TestResult(test=0, test_seed=seed, episodes=50, success_rate=evaluation.success_rate,
                          mean_steps=evaluation.mean_steps, mean_return=evaluation.mean_return)
        return RunRecord(experiment="crafted", label="crafted", run=0, seed=seed, key="0000000000", profile="smoke",
                         config={}, versions={}, git_commit=None, git_dirty=None, device="cpu", machine={},
                         started=0.0, wall_time=0.0, tests=[test])

    corner = [record(ConstantPolicy(np.array([1.0, 1.0], dtype=np.float32)), seed) for seed in (1, 2)]
    other = [record(ConstantPolicy(np.array([1.0, 0.37], dtype=np.float32)), seed) for seed in (1, 2)]
    table = schedule_comparison({("v", "processes"): corner, ("v", "lockstep"): other}).set_index("schedule")
    assert table.loc["processes", "runs at a corner"] == "2/2" and table.loc["lockstep", "runs at a corner"] == "0/2"
    assert table.loc["lockstep", "success difference"] == pytest.approx(
        table.loc["lockstep", "success %"] - table.loc["processes", "success %"])
    assert np.isnan(table.loc["processes", "success p"]) and 0 < table.loc["lockstep", "success p"] <= 1
    sentence = schedule_sentence(table.reset_index())
    lockstep = table.loc["lockstep"]
    assert sentence.startswith(f"v: lockstep {lockstep['success %']:.1f} % and {lockstep['mean steps']:.0f} mean "
                               f"steps, {lockstep['success difference']:+.1f} points")
    assert "from the runs in processes (p = " in sentence and "0/2 runs at a corner" in sentence
    assert "2 against 2 runs would miss" in sentence
    assert ("differ in" in sentence) == (lockstep["success p"] < 0.05 or lockstep["steps p"] < 0.05)
    assert schedule_sentence(table.reset_index().iloc[:1]) == "No variant has runs in both schedules yet."


def test_inverse_model_learns_to_reach_from_random_actions(one_thread):
    """On one torch thread, as the runner trains: with two threads beside a busy core the threads
    wait on each other (with a sweep on the other core this test took 26 minutes so, 10 s on one)."""
    data = collect_random_transitions("reacher/PlanarReacher-v0", episodes=100, seed=0)
    assert len(data) > 90_000 and np.abs(data.actions).max() <= 1.0
    model = train_inverse_model(data, batches=8000, batch_size=500, seed=0, device="cpu", progress=False)
    learned = evaluate_policy(InverseModelPolicy(model), episodes=200, seed=10_000)
    random = evaluate_policy(RandomPolicy(0), episodes=200, seed=10_000)
    # at this budget it is not yet above the best constant action (0.365 success against 0.93)
    assert learned.success_rate >= random.success_rate + 0.2, (learned.success_rate, random.success_rate)
    assert learned.mean_steps <= random.mean_steps - 150, (learned.mean_steps, random.mean_steps)


def test_inverse_model_data_pair_the_angles_before_with_the_gripper_after_each_action():
    data = collect_random_transitions("reacher/PlanarReacher-v0", episodes=5, seed=3, max_episode_steps=40)
    after = data.angles.astype(np.float64) * np.pi + data.actions * STEP_ANGLE  # the environment's step
    np.testing.assert_allclose(data.gripper, forward_kinematics(after)[1], atol=1e-5)
    before = forward_kinematics(data.angles.astype(np.float64) * np.pi)[1]
    assert np.abs(data.gripper - before).max() > 0.01  # the gripper before the action would not pass


def test_dart_transitions_read_the_fingertip_from_the_simulation():
    data = collect_random_transitions("reacher/DartReacher-v0", episodes=3, seed=0, max_episode_steps=50)
    assert 3 <= len(data) <= 150
    assert np.all(np.linalg.norm(data.gripper, axis=1) <= 0.21 + 1e-6)  # the fingertip's circle


def test_every_declared_experiment_has_a_protocol_under_every_profile():
    for profile in ("smoke", "quick", "full"):
        for name in EXPERIMENTS:
            specs = run_specs(name, get_profile(profile))
            assert specs and len({spec.key for spec in specs}) == len(specs)
    full = {name: run_specs(name, get_profile("full")) for name in EXPERIMENTS}
    assert len(full["physical_ddpg"]) == 15 and full["physical_ddpg"][0].config["steps"] == 1_600_000
    assert full["physical_async_ddpg"][0].config["workers"] == 16
    assert len(full["physical_inverse_model"]) == 3 and full["physical_inverse_model"][0].config["tests"] == 5
    assert full["physical_inverse_model_dart"][0].config["test_episodes"] == 500


def test_test_scores_are_one_row_per_test(output):
    records = run_experiments(["reference_random"], "smoke", progress=False)
    scores = scores_table(records)
    assert len(scores) == SMOKE.inverse_tests and set(scores["label"]) == {"uniformly random policy"}
    assert scores["seed"].nunique() == 1 and scores["test_seed"].nunique() == SMOKE.inverse_tests
    assert scores["test"].tolist() == list(range(SMOKE.inverse_tests))
    assert paths.output_root() == output


def test_the_cost_estimate_reproduces_the_measured_wall_time_and_scales_with_the_protocol(output):
    """Estimated for the profile its records came from, the cost is their wall time; for another
    profile it scales with that profile's steps and test episodes."""
    records = run_experiments(["physical_ddpg", "reference_jacobian"], get_profile("smoke", physical_runs=1),
                              progress=False)
    measured = get_profile("smoke", physical_runs=1)
    same = protocol_cost(measured, measured).set_index("experiment")
    for name in ("physical_ddpg", "reference_jacobian"):
        assert same.loc[name, "core-hours"] * 3600 == pytest.approx(records[name][0].wall_time, rel=1e-9)
    assert np.isnan(same.loc["physical_async_ddpg", "core-hours"])  # no record, no estimate
    longer = get_profile("smoke", physical_runs=3, physical_steps=3 * SMOKE.physical_steps, test_episodes=40)
    scaled = protocol_cost(measured, longer).set_index("experiment").loc["physical_ddpg"]
    record = records["physical_ddpg"][0]
    training = record.training_wall_time
    expected = 3 * (3 * training + (record.wall_time - training) * 40 / SMOKE.test_episodes)
    assert scaled["core-hours"] * 3600 == pytest.approx(expected, rel=1e-9) and scaled["runs"] == 3


def test_a_resumed_runs_cost_counts_the_training_of_every_attempt():
    """The committed full end-to-end run trained over three attempts (sessions): its record's wall
    time is the last attempt's, its training time the sum of all, and its cost is the latter."""
    record = load_records("endtoend_async_ddpg", "full")[0]
    assert record.training_wall_time > record.wall_time  # resumed
    cost = protocol_cost("full", "full", ["endtoend_async_ddpg"]).set_index("experiment").loc["endtoend_async_ddpg"]
    assert cost["core-hours"] * 3600 == pytest.approx(record.training_wall_time, rel=1e-9)  # lockstep: one core
    assert "1 resumed" in cost["measured on"]


def test_a_damaged_record_or_checkpoint_is_named_with_what_to_do(output):
    """A record cut short is not counted as a run, and reading it names the file and --force; a
    checkpoint cut short does not break the listing, which names it; ``train`` refuses a negative seed."""
    run_experiments("reference_random", "smoke", processes=1, progress=False)
    record = run_specs("reference_random", SMOKE)[0].path()
    record.write_bytes(record.read_bytes()[:300])
    spec = run_specs("physical_ddpg", SMOKE)[0]
    spec.checkpoint().parent.mkdir(parents=True, exist_ok=True)
    spec.checkpoint().write_bytes(b"PK\x03\x04 cut short")
    listing = subprocess.run([sys.executable, "-m", "reacher.experiments", "list", "--profile", "smoke"],
                             env={**os.environ, "REACHER_OUTPUT": str(output)}, capture_output=True, text=True,
                             check=True).stdout
    lines = {line.split()[0]: line for line in listing.splitlines()}
    assert lines["reference_random"].endswith(f" 0/1; damaged, to delete or rerun with --force: {record.name}")
    assert "damaged checkpoint" in lines["physical_ddpg"] and spec.checkpoint().name in lines["physical_ddpg"]
    with pytest.raises(ValueError, match=f"{record.name} is not a whole record.*--force"):
        load_records("reference_random", SMOKE)
    with pytest.raises(ValueError, match="seed=-1; expected an int ≥ 0"):
        train("ddpg", steps=10, seed=-1, progress=False)
