"""Every committed record is found where the current code looks for it: under its experiment's
folder, named by the key its run has now (:attr:`reacher.experiments.runs.RunSpec.key`). A change
that alters a key (a new field whose default is not left out of the protocol, a renamed
experiment, a changed protocol) would leave the committed results unread; this test lists them.
And a record is one typed object (:class:`reacher.experiments.RunRecord`), written and read in one
module: every committed record read and written again is the same bytes, a damaged file is named,
and a sweep hands back the records its runs returned, the same that are read from disk later."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from reacher import paths
from reacher.experiments import (
    EXPERIMENTS, RunRecord, TestResult, load_records, read_record, run_experiments, run_specs, write_record,
)
from reacher.profiles import get_profile

RESULTS = paths.ROOT / "results"


def committed_records(profile: str) -> list[Path]:
    """The run records committed under ``results/<profile>/`` (``<experiment>/seed*.json``)."""
    return sorted((RESULTS / profile).glob("*/seed*.json"))


def orphans(profile: str) -> list[str]:
    """The committed records of ``profile`` that no run of the current code reads: the path of each
    under ``results/<profile>/``, and why."""
    found: dict[tuple[str, str], set[str]] = {}  # (experiment, device) -> the file names of its runs
    lost = []
    for path in committed_records(profile):
        name = path.parent.name
        if name not in EXPERIMENTS:
            lost.append(f"{path.relative_to(RESULTS)} (no experiment {name!r} is declared)")
            continue
        device = read_record(path).config["device"]  # part of the key: the one its run asked for
        if (name, device) not in found:
            found[name, device] = {spec.filename for spec in run_specs(name, get_profile(profile), device)}
        if path.name not in found[name, device]:
            lost.append(f"{path.relative_to(RESULTS)} (not among the runs {sorted(found[name, device])})")
    return lost


@pytest.mark.parametrize("profile, at_least", [("quick", 150), ("full", 20)])
def test_every_committed_record_is_found_under_the_key_the_code_computes(profile, at_least):
    assert len(committed_records(profile)) >= at_least, "the committed records were not found at all"
    lost = orphans(profile)
    assert not lost, f"{len(lost)} committed records are no longer found under their keys:\n" + "\n".join(lost)


def test_the_schedule_at_its_default_is_left_out_of_the_key():
    """The lockstep schedule came after the process schedule's records: the default stays out of
    the protocol, so those records keep their keys."""
    record = read_record(next((RESULTS / "quick" / "physical_async_ddpg").glob("seed*.json")))
    assert "schedule" not in record.config["hyperparameters"]


def test_every_committed_record_reads_and_writes_back_the_same_bytes():
    """Read as a :class:`RunRecord` and written again, each committed record is its file byte for
    byte: the same keys in the same order and the same values, whatever its method wrote (no
    learning record, fields of its own before or after the tests, tests without each episode's steps)."""
    records = [path for profile in ("quick", "full") for path in committed_records(profile)]
    kinds = set()
    for path in records:
        record = read_record(path)
        assert json.dumps(record.to_dict(), indent=1) + "\n" == path.read_text(), path.relative_to(RESULTS)
        assert record.path == path and all(isinstance(test, TestResult) for test in record.tests)
        kinds.add((record.learning is None, record.diagnostics is None, record.training_wall_time is None,
                   tuple(record.extra), any(test.episode_steps is None for test in record.tests)))
    assert len(kinds) >= 6, "the committed records no longer hold the kinds this test is meant for"


def test_a_records_common_fields_are_attributes_and_its_methods_own_are_extra():
    pretraining = read_record(next((RESULTS / "quick" / "pretrain_forward_clean").glob("seed*.json")))
    assert pretraining.tests == [] and pretraining.learning is None and pretraining.training_wall_time > 0
    assert list(pretraining.extra) == ["model", "batches_per_second", "memory", "errors", "losses"]
    old = load_records("physical_ddpg", "quick")[0]  # made before each episode's steps were kept
    assert old.tests[0].episode_steps is None and old.tests[0].episode_successes is None
    assert "episode_steps" not in old.tests[0].to_dict()
    ddpg = load_records("physical_async_ddpg_lockstep", "quick")[0]
    assert ddpg.tests[0].episodes == len(ddpg.tests[0].episode_steps) and 0 <= ddpg.tests[0].success_rate <= 1
    assert ddpg.diagnostics["final"]["step"] == ddpg.config["steps"] and ddpg.learning["step"]
    # made in code, without a file's order: the head, the method's fields, the common optional ones, the tests
    made = dataclasses.replace(ddpg, layout=(), extra={"note": 1})
    assert list(made.to_dict())[-5:] == ["note", "diagnostics", "training_wall_time", "learning", "tests"]
    assert RunRecord.from_dict(made.to_dict()) == made
    with pytest.raises(ValueError, match=r"extra fields \['label'\] are the record's own fields"):
        dataclasses.replace(ddpg, extra={"label": "twice"})


def test_a_record_cut_short_or_not_a_record_is_named_with_what_to_do(tmp_path):
    source = committed_records("quick")[0]
    record = read_record(source)
    path = tmp_path / source.name
    write_record(path, record)
    assert path.read_bytes() == source.read_bytes() and read_record(path) == record
    path.write_bytes(source.read_bytes()[:300])
    with pytest.raises(ValueError, match=rf"{path} is not a whole record .*--force"):
        read_record(path)
    path.write_text(json.dumps({"tests": [], "label": "no head"}))
    with pytest.raises(ValueError, match=rf"{path} is not a run's record: no experiment, run, .*--force"):
        read_record(path)
    path.write_text("[]")
    with pytest.raises(ValueError, match=rf"{path} is not a run's record \(no tests\)"):
        read_record(path)


def test_a_sweep_returns_the_records_its_runs_returned_the_same_that_are_read_later(tmp_path, monkeypatch):
    """Each new record comes back from its run, not read back from disk: equal to what
    ``load_records`` reads afterwards, field by field and byte by byte; one finished before the
    sweep is read from its file."""
    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    first = run_experiments(["reference_jacobian"], "smoke", processes=1, progress=False)
    both = run_experiments(["reference_jacobian", "reference_random"], "smoke", processes=1, progress=False)
    for name in ("reference_jacobian", "reference_random"):
        (record,) = both[name]
        (read,) = load_records(name, "smoke")
        assert isinstance(record, RunRecord) and record == read and record.path == read.path
        assert json.dumps(record.to_dict(), indent=1) + "\n" == read.path.read_text()
    assert both["reference_jacobian"] == first["reference_jacobian"]  # read, not computed again
    random = both["reference_random"][0]
    assert random.tests[0].episodes == random.config["test_episodes"] and random.profile == "smoke"
