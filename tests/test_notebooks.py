"""Every notebook, executed with papermill at the smoke profile, and the notebooks' committed form."""

import json
import re

import nbformat
import pytest
from PIL import Image

from reacher import paths
from reacher.reporting.notebooks import notebook_paths, run_notebook
from reacher.reporting.plots import FIGURE_MESSAGE
from test_jupyterlab import BROWSER_INSTALLED, NOTEBOOK as BROWSER_NOTEBOOK

NOTEBOOKS = notebook_paths()


def stream_text(notebook) -> str:
    return "".join(output.get("text", "") for cell in notebook.cells if cell.cell_type == "code"
                   for output in cell.get("outputs", []) if output.get("output_type") == "stream")


def test_there_are_notebooks():
    assert [p.name for p in NOTEBOOKS][:1] == ["01_environments.ipynb"]


def in_jupyterlab(path) -> bool:
    """Whether ``tests/test_jupyterlab.py`` executes this notebook at smoke (and checks what it
    wrote, with :func:`check_figures` and :func:`check_training_algorithms_tables`): where a
    browser is installed. It is then executed once, not twice (230 s at smoke)."""
    return path.stem == BROWSER_NOTEBOOK and BROWSER_INSTALLED


@pytest.mark.parametrize("path", [
    pytest.param(path, marks=pytest.mark.skipif(in_jupyterlab(path), reason=f"{path.stem} is executed at smoke in "
                                                "JupyterLab by tests/test_jupyterlab.py, which checks the same"))
    for path in NOTEBOOKS], ids=lambda p: p.stem)
def test_notebook_runs_at_smoke_profile_and_writes_its_figures(path, tmp_path, monkeypatch):
    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))  # never overwrite the committed artefacts
    executed = nbformat.read(run_notebook(path, tmp_path / path.name, profile="smoke"), as_version=4)
    check_figures(stream_text(executed), tmp_path, path.name)
    tables = tmp_path / "results" / "smoke" / "tables"
    if path.stem == "01_environments":
        check_environment_tables(tables)
    if path.stem == "03_training_algorithms":
        check_training_algorithms_tables(tables)
    if path.stem == "04_physical_states":
        check_physical_states_numbers(tables)
        check_physical_states_table(tmp_path / "results" / "smoke" / "tables" / "experimentsPhysicalStates.csv")
        check_ablation_table(tmp_path / "results" / "smoke" / "tables" / "ablationCornerPolicies.csv")
        check_schedule_comparison(tables / "scheduleComparison.csv")
        check_beyond_table(tables / "beyondThesisPhysicalStates.csv")
    if path.stem == "05_pretraining":
        check_hybrid_tables(tmp_path / "results" / "smoke" / "tables")
    if path.stem == "06_pixels":
        check_pixel_tables(tmp_path / "results" / "smoke" / "tables")


def check_figures(text: str, output, name: str) -> None:
    """The figures a notebook's output reports are PNGs under its output folder (named relative to it)."""
    figures = re.findall(rf"{FIGURE_MESSAGE}(\S+\.png)", text)
    assert figures, f"{name} reported no figure"
    for figure in figures:
        assert not figure.startswith("/") and (output / figure).is_file(), figure
        with Image.open(output / figure) as image:
            assert image.format == "PNG" and min(image.size) >= 100


def check_training_algorithms_tables(tables) -> None:
    """What notebook 03 writes at smoke."""
    check_hyperparameter_table(tables / "hyperparameters.csv")
    check_pendulum_table(tables / "pendulumCheck.csv")
    check_schedule_throughput(tables / "scheduleThroughput.csv")
    check_mujoco_table(tables / "mujocoReacherCheck.csv")


def check_beyond_table(csv):
    """Notebook 04's extension rows: each beyond-the-thesis experiment a row with its runs, marked as
    beyond the thesis, beside the thesis' algorithms; 'reaches' exactly where the mean steps are
    below the best constant action's and no run is at a corner."""
    import pandas as pd

    from reacher.experiments import EXPERIMENTS
    from reacher.profiles import get_profile

    table = pd.read_csv(csv, keep_default_na=False).set_index("experiment")
    from reacher.experiments import run_specs

    beyond = {e.label: name for name, e in EXPERIMENTS.items() if e.thesis_section == "6.1, beyond the thesis"}
    extensions = list(beyond)
    assert len(extensions) == 7 and set(extensions) <= set(table.index)
    assert (table.loc[extensions, "beyond the thesis"] == "yes").all()
    for label, name in beyond.items():  # every planned run of each is in its row
        assert int(table.loc[label, "n"]) == len(run_specs(name, get_profile("smoke"))), label
    assert table.loc["DDPG baseline", "beyond the thesis"] == "no"
    best = float(table.loc[EXPERIMENTS["reference_constant"].label, "mean steps"])
    for label in extensions:
        row = table.loc[label]
        expected = float(row["mean steps"]) < best and str(row["runs at a corner"]).startswith("0 of")
        assert (row["reaches"] == "reaches") == expected, (label, row["reaches"])


def check_mujoco_table(csv):
    """The MuJoCo check: our DDPG and SB3's TD3 with the profile's runs, beside the random policy
    and the published returns; every return of a 50-step episode is negative and finite."""
    import pandas as pd

    from reacher.profiles import get_profile

    table = pd.read_csv(csv)
    runs = get_profile("smoke").mujoco_runs
    sources = table["source"].tolist()
    for source in ("our DDPG baseline", "TD3 (Stable-Baselines3)"):
        assert any(s.startswith(f"{source} ({runs} run") for s in sources), (source, sources)
    assert "uniformly random policy" in sources and "TD3 (Fujimoto et al. 2018)" in sources
    assert table["return"].between(-200, 0).all()


def check_environment_tables(tables):
    """Notebook 01's numbers: the Jacobian controller always reaches, the random policy seldom; the
    fast renderer draws what matplotlib draws."""
    import pandas as pd

    policies = pd.read_csv(tables / "referencePolicies.csv").set_index("policy")
    assert policies.loc["Jacobian controller", "success rate"] == 1.0
    assert policies.loc["uniformly random", "success rate"] <= 0.3
    assert policies.loc["Jacobian controller", "mean steps"] < 150 < policies.loc["uniformly random", "mean steps"]
    agreement = pd.read_csv(tables / "rendererAgreement.csv")
    assert len(agreement) == 2 and (agreement["IoU mean"] >= 0.9).all()


def check_hyperparameter_table(csv):
    """tab:hyperparameters shows every field of Hyperparameters() with its value, the thesis' six first."""
    import dataclasses

    import pandas as pd

    from reacher.profiles import THESIS_HYPERPARAMETERS, Hyperparameters

    table = pd.read_csv(csv, keep_default_na=False)
    hp = Hyperparameters()
    labels = {THESIS_HYPERPARAMETERS.get(f.name, f.name.replace("_", " ")): f.name for f in dataclasses.fields(hp)}
    assert sorted(table["parameter"]) == sorted(labels) and len(table) == len(dataclasses.fields(hp))
    for parameter, value in zip(table["parameter"], table["value"]):
        assert str(value) == str(getattr(hp, labels[parameter])), parameter
    assert list(table["parameter"][:6]) == list(THESIS_HYPERPARAMETERS.values())


def check_pendulum_table(csv):
    """The Pendulum-v1 table holds the numbers of the runner's record ``pendulum_sb3_check``: both
    implementations' test returns, each within what a 200-step Pendulum episode can return."""
    import pandas as pd

    from reacher.experiments import load_records

    (record,) = load_records("pendulum_sb3_check", "smoke")
    table = pd.read_csv(csv)
    assert table["implementation"].tolist() == ["ours", "Stable-Baselines3"]
    assert table["test return (mean)"].tolist() == pytest.approx(record.extra["comparison"]["test return (mean)"])
    assert ((-3300 < table["test return (mean)"]) & (table["test return (mean)"] < 0)).all()
    curves = pd.DataFrame(record.extra["curves"])
    assert set(curves["implementation"]) == {"ours", "Stable-Baselines3"}
    assert curves["step"].max() <= record.config["steps"]


def check_schedule_throughput(csv):
    """Both schedules of both variants on both observations, each rate divided by its cores, and
    the speed-up per core the ratio of the two rows' rates per core."""
    import pandas as pd

    table = pd.read_csv(csv)
    assert len(table) == 8 and set(table["schedule"]) == {"processes", "lockstep"}
    assert (table.loc[table["schedule"] == "lockstep", "cores"] == 1).all()
    assert (table["steps/s (whole run)"] > 0).all()
    assert table["per core (whole run)"].tolist() == pytest.approx(
        (table["steps/s (whole run)"] / table["cores"]).tolist())
    for (_, _), pair in table.groupby(["algorithm", "observation"]):
        rate = pair.set_index("schedule")["per core (whole run)"]
        assert pair["speedup per core (whole run)"].tolist() == pytest.approx(
            [rate["lockstep"] / rate["processes"]] * 2)


def check_schedule_comparison(csv):
    """One row per variant and schedule, each with its profile's runs, read from the runner's records:
    the process schedule's side in processes, the lockstep side smoke's own rows (lockstep at smoke)."""
    import pandas as pd

    from reacher.experiments import load_records
    from reacher.profiles import get_profile

    in_processes, smoke = get_profile("smoke", parallel_schedule="processes"), get_profile("smoke")
    table = pd.read_csv(csv)
    assert table[["variant", "schedule"]].values.tolist() == [
        ["distributed DDPG", "processes"], ["distributed DDPG", "lockstep"],
        ["asynchronous DDPG", "processes"], ["asynchronous DDPG", "lockstep"]]
    for (name, profile), row in zip([(name, profile) for name in ("physical_distributed_ddpg", "physical_async_ddpg")
                                     for profile in (in_processes, smoke)], table.to_dict("records")):
        records = load_records(name, profile)
        assert row["n"] == len(records) == 2
        assert row["success %"] == pytest.approx(
            100 * sum(r.tests[0].success_rate for r in records) / len(records))
        assert all(r.config["hyperparameters"].get("schedule", "processes") == row["schedule"] for r in records)
        if row["schedule"] == "lockstep":
            assert 0 <= row["success p"] <= 1


def check_physical_states_numbers(tables):
    """Each row's n is its protocol's number of tests, and its interval is the bootstrap of its raw scores."""
    import pandas as pd

    from reacher.experiments import EXPERIMENTS, run_specs
    from reacher.profiles import get_profile
    from reacher.reporting.success import interval

    smoke = get_profile("smoke")
    table = pd.read_csv(tables / "experimentsPhysicalStates.csv").set_index("experiment")
    raw = pd.read_csv(tables / "rawScoresPhysicalStates.csv")
    for name, declared in EXPERIMENTS.items():
        if declared.thesis_section != "6.1":
            continue
        specs = run_specs(name, smoke)
        assert table.loc[declared.label, "n"] == len(specs) * specs[0].config["tests"], name
        scores = raw.loc[raw["label"] == declared.label, "success_percent"].to_numpy()
        kind, low, high = interval(scores)
        assert table.loc[declared.label, "interval"] == kind
        assert (table.loc[declared.label, "low"], table.loc[declared.label, "high"]) == pytest.approx((low, high))
        assert table.loc[declared.label, "mean"] == pytest.approx(scores.mean())


def check_physical_states_table(csv):
    """tab:experimentsPhysicalStates: every row with its spread, interval, protocol, corner runs and
    verdict, the thesis' beside; the reference policies and the four corners as rows."""
    import pandas as pd

    table = pd.read_csv(csv).set_index("experiment")
    thesis_rows = ["inverse model", "DDPG baseline", "distributed DDPG", "asynchronous DDPG", "inverse model, Dart"]
    assert list(table.index[:5]) == thesis_rows
    corners = ["corner (+1, +1)", "corner (+1, -1)", "corner (-1, +1)", "corner (-1, -1)"]
    assert list(table.index[5:]) == ["uniformly random policy", "best constant action", "Jacobian controller", *corners]
    assert (table["n"] >= 2).all() and table[["mean", "SD", "max", "min", "low", "high"]].notna().all().all()
    assert ((table["min"] <= table["mean"]) & (table["mean"] <= table["max"])).all()
    assert ((table["low"] <= table["mean"]) & (table["mean"] <= table["high"])).all()
    assert table["protocol"].str.len().gt(0).all() and table["verdict"].str.len().gt(0).all()
    reach = table["direct reach"]  # a number where the records keep each episode's steps, else "not recorded"
    assert (table.loc[corners, "runs at a corner"] == "1 of 1").all() and (reach[corners].astype(float) == 0).all()
    assert (float(reach["Jacobian controller"]) == 100
            and table.loc["inverse model, Dart", "runs at a corner"] == "not checked")
    assert table.loc["DDPG baseline", "thesis protocol"] == "15 runs × 1.6 M steps, 100 test episodes"
    assert (table.loc["DDPG baseline", "thesis mean"] == 49.40
            and table.loc["inverse model, Dart", "thesis mean"] == 99.00)
    assert table.loc["Jacobian controller", "mean"] > table.loc["uniformly random policy", "mean"]


def check_ablation_table(csv):
    """The ablation: one row per declared cell and variant, each with its runs, corners counted
    out of them, and agreement shares."""
    import pandas as pd

    from reacher.experiments import ABLATION_BASELINE_CELLS, ABLATION_CELLS
    from reacher.profiles import get_profile

    table = pd.read_csv(csv)
    runs = get_profile("smoke").ablation_runs
    assert len(table) == 2 * len(ABLATION_CELLS) + len(ABLATION_BASELINE_CELLS)
    assert (table["n"] == runs).all() and table["at a corner at the end"].str.endswith(f"/{runs}").all()
    assert table[["agreement early", "agreement at the end"]].apply(lambda c: c.between(0, 1)).all().all()
    assert set(table["variant"]) == {"ddpg", "distributed_ddpg", "async_ddpg"}


def test_the_raw_scores_notebook_reads_every_record_and_computes_no_run(tmp_path, monkeypatch):
    """Notebook 07 after a few smoke runs: each thesis row with runs gets our numbers and a verdict,
    the others say so; its raw scores are every test of those runs, and it adds no record."""
    import pandas as pd

    from reacher.experiments import run_experiments

    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    records = run_experiments(["physical_inverse_model", "physical_ddpg"], "smoke", progress=False)
    before = sorted(tmp_path.glob("results/smoke/*/*.json"))
    # overrides as papermill's -p passes it: a JSON string
    run_notebook("07", tmp_path / "07.ipynb", profile="smoke", overrides="{}")
    assert sorted(tmp_path.glob("results/smoke/*/*.json")) == before
    table = pd.read_csv(tmp_path / "results/smoke/tables/thesisComparison.csv").set_index("experiment")
    assert len(table) == 14 and table.loc["DDPG baseline", "n"] == len(records["physical_ddpg"])
    scores = [100 * t.success_rate for r in records["physical_ddpg"] for t in r.tests]
    assert table.loc["DDPG baseline", "mean"] == pytest.approx(sum(scores) / len(scores))
    assert table.loc["DDPG baseline", "verdict"] != "no runs yet" and table.loc["DDPG baseline", "records"] == "smoke"
    assert table["thesis mean"].notna().all() and table.loc["distributed DDPG", "verdict"] == "no runs yet"
    assert (table.loc[table["n"] == 0, "verdict"] == "no runs yet").all()
    raw = pd.read_csv(tmp_path / "results/smoke/tables/rawScores.csv")
    assert len(raw) == sum(len(r.tests) for runs in records.values() for r in runs)


def test_a_section_beyond_quick_without_all_its_runs_shows_the_quick_records_and_computes_nothing(
        tmp_path, monkeypatch):
    """``records_or_quick`` at full, where one of two experiments has full runs and the other none
    (hours each, beyond what a notebook starts unasked): both come from the quick profile, which it
    returns, and no record is written; its section says so in a banner and saves no table. Where
    every experiment has its runs, the profile's own, no banner, and its tables are saved."""
    import shutil

    import pandas as pd

    from reacher.experiments import records_or_quick
    from reacher.profiles import get_profile
    from reacher.reporting.tables import save_table

    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    for profile, name in (("quick", "physical_ddpg"), ("quick", "physical_async_ddpg"), ("full", "physical_ddpg")):
        shutil.copytree(paths.ROOT / "results" / profile / name, tmp_path / "results" / profile / name,
                        ignore=shutil.ignore_patterns("checkpoints"))
    before = sorted(tmp_path.glob("results/*/*/*.json"))
    full = get_profile("full")
    section = records_or_quick(["physical_ddpg", "physical_async_ddpg"], full, progress=False)
    records, shown = section.records, section.profile
    assert shown.name == "quick" and sorted(tmp_path.glob("results/*/*/*.json")) == before
    # quick's numbers are shown under a banner that says so, and never saved as full's
    assert not section.saves and "`full`" in section.banner("this table is") and "`quick`" in section.banner("x")
    assert save_table(pd.DataFrame({"a": [1]}), "sectionTable", section) is None
    assert not list(tmp_path.glob("results/*/tables/sectionTable.*"))
    assert {name: {r.profile for r in runs} for name, runs in records.items()} == {
        "physical_ddpg": {"quick"}, "physical_async_ddpg": {"quick"}}
    assert len(records["physical_async_ddpg"]) == len(
        list((tmp_path / "results/quick/physical_async_ddpg").glob("*.json")))
    section = records_or_quick(["physical_ddpg"], full, progress=False)
    assert section.profile is full and {r.profile for r in section["physical_ddpg"]} == {"full"}
    assert section.saves and section.banner("this table is") == ""
    saved = save_table(pd.DataFrame({"a": [1]}), "sectionTable", section)
    assert saved == tmp_path / "results/full/tables/sectionTable.csv"


def test_a_section_without_runs_it_may_not_compute_names_them(tmp_path, monkeypatch):
    """``records_or_quick`` where an experiment has no run and the notebook may not compute it
    (its ``unasked_core_hours``; at quick, with an override that changes the run keys, say) raises
    an error that names it and how to compute it, instead of handing the section an empty list."""
    import shutil

    from reacher.experiments import records_or_quick
    from reacher.profiles import get_profile

    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    shutil.copytree(paths.ROOT / "results" / "quick" / "physical_ddpg",
                    tmp_path / "results" / "quick" / "physical_ddpg",
                    ignore=shutil.ignore_patterns("checkpoints"))
    before = sorted(tmp_path.glob("results/*/*/*.json"))
    for profile in (get_profile("quick", unasked_core_hours=0.001), get_profile("full")):
        with pytest.raises(LookupError, match=r"no runs of \['physical_async_ddpg'\] at the 'quick' profile.*"
                                              r"reacher.experiments run physical_async_ddpg --profile quick"):
            records_or_quick(["physical_ddpg", "physical_async_ddpg"], profile, progress=False)
    assert sorted(tmp_path.glob("results/*/*/*.json")) == before  # nothing computed


def check_hybrid_tables(tables):
    """tab:experimentsHybrid's 7 rows with our spread beside the thesis' max (and its mean from its
    raw scores); every pretrained model's held-out errors; the RL speed on encoded pixels."""
    import pandas as pd

    from reacher.profiles import get_profile

    smoke = get_profile("smoke")
    hybrid = pd.read_csv(tables / "experimentsHybrid.csv").set_index("experiment")
    assert len(hybrid) == 7 + 3 + 4 and (hybrid["verdict"] == "reference").sum() == 7  # the references and the corners
    hybrid = hybrid[hybrid["verdict"] != "reference"]
    assert len(hybrid) == 7 and (hybrid["n"] == smoke.pretrain_runs * smoke.hybrid_runs).all()
    assert hybrid[["mean", "SD", "max", "min", "low", "high", "mean steps"]].notna().all().all()
    assert hybrid["protocol"].str.startswith(
        f"{smoke.pretrain_runs} pretraining of {smoke.pretrain_batches:,} batches").all()
    assert hybrid["thesis protocol"].str.startswith("2 pretrainings of 100,000 batches").all()
    assert hybrid["runs at a corner"].str.endswith(f" of {smoke.pretrain_runs * smoke.hybrid_runs}").all()
    assert hybrid.loc["autoencoder w. physical states, background no", "thesis max"] == 90
    assert hybrid.loc["internal model, background yes", "thesis mean"] == pytest.approx(302 / 6)
    raw = pd.read_csv(tables / "rawScoresHybrid.csv")
    assert len(raw) == 7 and raw["thesis"].str.count(",").eq(5).all()
    errors = pd.read_csv(tables / "statePredictionErrors.csv")
    assert (len(errors) == 7
            and errors[["shoulder error °", "elbow error °", "target error (reach)"]].notna().all().all())
    assert errors.query("kind == 'autoencoder'")["reconstruction MSE"].notna().all()
    speed = pd.read_csv(tables / "encodedTrainingSpeed.csv")
    assert list(speed["observation"]) == ["physical states", "encoded pixels"] and (speed["steps/s"] > 0).all()
    # the budget ladder: each rung at its own budgets, its model's errors beside its runs' score
    ladder = pd.read_csv(tables / "budgetLadderHybrid.csv")
    rungs = ladder.dropna(subset=["rung"])
    assert list(rungs["rung"]) == [1, 2, 3] and (ladder["verdict"] == "reference").sum() == 7
    assert list(rungs["pretraining batches"]) == list(smoke.ladder_batches)
    assert list(rungs["RL steps"]) == list(smoke.ladder_steps)
    assert (rungs["n"] == smoke.pretrain_runs * smoke.ladder_runs).all()
    assert rungs[["target error (reach)", "shoulder error °", "mean", "mean steps"]].notna().all().all()


def check_pixel_tables(tables):
    """Thesis 6.3's rows: the full autoencoder beside the thesis' six raw scores, every planar
    pixel-only model's runs with their spread, and each model's errors beside its yardstick."""
    import pandas as pd

    from reacher.profiles import get_profile

    smoke = get_profile("smoke")
    summary = pd.read_csv(tables / "experimentsPixels.csv").set_index("experiment")
    references = summary.index[summary["verdict"] == "reference"]
    assert len(references) == 7 and (summary.loc[references, "n"] == smoke.inverse_tests).all()
    summary = summary.drop(references)
    assert len(summary) == 4 and (summary["n"] == smoke.pretrain_runs * smoke.hybrid_runs).all()
    assert summary.loc["full autoencoder", "thesis max"] == 25
    assert summary.loc["full autoencoder", "thesis mean"] == pytest.approx(55 / 6)
    raw = pd.read_csv(tables / "rawScoresPixels.csv").set_index("experiment")
    assert raw.loc["full autoencoder", "thesis"] == "25, 12, 8, 5, 3, 2"
    assert raw.filter(like="ours").iloc[:, 0].str.count(",").eq(smoke.pretrain_runs * smoke.hybrid_runs - 1).all()
    errors = pd.read_csv(tables / "pixelModelErrors.csv").set_index("model")
    assert len(errors) == 5 and errors.filter(like="probe").notna().all().all()
    for model, error, yardstick in [("full autoencoder", "reconstruction MSE", "mean frame's MSE"),
                                    ("full autoencoder, Dart", "reconstruction MSE", "mean frame's MSE"),
                                    ("inverse model on pixels", "action MSE", "no action's MSE"),
                                    ("forward model on the full autoencoder's code", "next code MSE",
                                     "unchanged code's MSE")]:
        assert errors.loc[model, [error, yardstick]].notna().all(), model
    assert errors.loc["variational autoencoder", ["KL per frame", "active code units"]].notna().all()
    endtoend = pd.read_csv(tables / "experimentsEndToEnd.csv").set_index("experiment").drop(references)
    from reacher.experiments import SHARED_ENDTOEND

    # the parallel variants with the probe's fixes cost hours even at smoke: their rows say they have no runs yet
    shared = endtoend.loc[list(SHARED_ENDTOEND.values())]
    assert (shared["n"] == 0).all() and (shared["verdict"] == "no runs yet").all()
    endtoend = endtoend.drop(shared.index)
    assert len(endtoend) == 4 and (endtoend["n"] == smoke.endtoend_runs).all()
    assert endtoend.loc["end-to-end asynchronous DDPG", "thesis mean"] == 87
    assert (endtoend.loc["end-to-end asynchronous DDPG", "thesis protocol"]
            == "1 run (steps not stated), 500 test episodes")
    assert ((endtoend["interval"] == "none (n = 1)").all()
            and endtoend["verdict"].str.startswith("one run, no interval").all())
    speed = pd.read_csv(tables / "pixelTrainingSpeed.csv")
    from reacher.learning.algorithms import ALGORITHMS

    # every algorithm on frames, and those that also learn from states on states
    assert len(speed) == sum(1 if learner.frames_only else 2 for learner in ALGORITHMS.values())
    assert (speed["steps/s"] > 0).all()
    assert set(speed.query("observation == 'pixels'")["learner"]) == {
        "ddpg", "drq_ddpg", "distributed_ddpg", "async_ddpg", "shared_encoder_ddpg", "vectorised_ddpg"}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_committed_without_outputs_and_has_a_parameters_cell(path):
    notebook = json.loads(path.read_text())
    code = [cell for cell in notebook["cells"] if cell["cell_type"] == "code"]
    assert all(not cell.get("outputs") and cell.get("execution_count") is None for cell in code), \
        f"{path.name} has outputs; clear them before committing"
    tagged = [cell for cell in code if "parameters" in cell.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1 and "profile = " in "".join(tagged[0]["source"])
    # JupyterLab opens it on this clone's kernel, the one dev.py registers inside .venv
    assert notebook["metadata"]["kernelspec"]["name"] == "reacher", \
        f"{path.name} names kernel {notebook['metadata']['kernelspec']}"


def test_unknown_parameter_or_profile_is_a_clear_error():
    with pytest.raises(ValueError, match=r"no parameter\(s\) \['episodes'\]"):
        run_notebook("01", profile="smoke", episodes=3)
    with pytest.raises(ValueError, match="unknown profile 'tiny'"):
        run_notebook("01", profile="tiny")
    with pytest.raises(ValueError, match="no notebook '99'"):
        run_notebook("99")


def test_papermill_with_a_parameter_the_notebook_does_not_take_stops_at_the_first_cell(tmp_path, monkeypatch):
    """``papermill … -p nosuch 3`` only warns and would run the notebook without it: the notebook's
    first cell names the parameter, and nothing after it runs."""
    import papermill

    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    with pytest.raises(papermill.PapermillExecutionError, match=r"unknown notebook parameter 'nosuch'; this notebook "
                                                                r"takes \['overrides', 'profile'\]"):
        papermill.execute_notebook(str(paths.NOTEBOOKS / "07_raw_scores.ipynb"), str(tmp_path / "out.ipynb"),
                                   parameters={"profile": "smoke", "nosuch": 3}, kernel_name="python3",
                                   cwd=str(paths.NOTEBOOKS), progress_bar=False,
                                   kernel_manager_class="reacher.reporting.notebooks.LocalKernelManager")
    assert not (tmp_path / "results").exists()


def test_notebook_parameters_take_overrides_as_json_and_name_a_wrong_one():
    from reacher.reporting.notebooks import notebook_profile

    assert notebook_profile("smoke", '{"reference_episodes": 7}').reference_episodes == 7
    assert notebook_profile("smoke", {"reference_episodes": 7}).reference_episodes == 7
    assert notebook_profile("smoke", "").reference_episodes == notebook_profile("smoke", {}).reference_episodes == 20
    with pytest.raises(ValueError, match=r"overrides='\{reference_episodes: 7\}' is not JSON"):
        notebook_profile("smoke", "{reference_episodes: 7}")
    with pytest.raises(ValueError, match=r"overrides=\[1\]; expected a mapping"):
        notebook_profile("smoke", [1])
    with pytest.raises(ValueError, match="profile parameter reference_episodes='7' must be of type int"):
        notebook_profile("smoke", '{"reference_episodes": "7"}')
    with pytest.raises(ValueError, match=r"profile='tiny'; expected one of \['full', 'quick', 'smoke'\]"):
        notebook_profile("tiny")
    with pytest.raises(ValueError, match=r"processes=0; expected None \(one per core\) or a positive int"):
        notebook_profile("smoke", processes=0)
    with pytest.raises(ValueError, match="rerun='yes'; expected True or False"):
        notebook_profile("smoke", rerun="yes")
    with pytest.raises(ValueError, match="device=3; expected a torch device's name"):
        notebook_profile("smoke", device=3)
    with pytest.raises(ValueError, match="unknown notebook parameter 'episodes'"):
        notebook_profile("smoke", episodes=3)


def test_paths_resolve_from_the_repository_root(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    assert (paths.ROOT / "pyproject.toml").exists()
    assert paths.NOTEBOOKS == paths.ROOT / "notebooks"
    monkeypatch.delenv("REACHER_OUTPUT", raising=False)
    assert paths.output_root() == paths.ROOT


def test_reproduce_prints_no_warning(tmp_path):
    """What `python3 dev.py reproduce` prints for a notebook: its name and its executed copy, and
    no warning a user must learn to ignore (the kernel's unencrypted-TCP one, for instance)."""
    import os
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "reacher.reporting.notebooks", "--profile", "smoke", "--only", "07"],
                          env={**os.environ, "REACHER_OUTPUT": str(tmp_path)}, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    printed = done.stdout + done.stderr
    assert "executed copy" in printed and "warning" not in printed.lower(), printed[-2000:]


def test_an_executed_notebook_is_the_same_bytes_when_executed_again(tmp_path, monkeypatch):
    """Executed twice on the same records, a notebook's copy is byte for byte the same: no kernel or
    papermill timestamp, duration, random cell id, widget id or checkout path in it (the committed
    report stays unchanged by a plain ``reproduce``), while its outputs are kept."""
    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    first = run_notebook("07", tmp_path / "first" / "07.ipynb", profile="smoke").read_bytes()
    second = run_notebook("07", tmp_path / "second" / "07.ipynb", profile="smoke").read_bytes()
    assert first == second
    executed = json.loads(first)
    assert not re.search(rb"20\d\d-\d\d-\d\dT\d\d:", first) and b"widget-view" not in first
    assert executed["metadata"]["papermill"]["input_path"] == "notebooks/07_raw_scores.ipynb"
    assert sum(len(cell.get("outputs", [])) for cell in executed["cells"]) > 5
