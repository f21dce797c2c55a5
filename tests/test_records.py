"""Every committed record is found where the current code looks for it: under its experiment's
folder, named by the key its run has now (:attr:`reacher.experiments.runs.RunSpec.key`). A change
that alters a key (a new field whose default is not left out of the protocol, a renamed
experiment, a changed protocol) would leave the committed results unread; this test lists them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from reacher import paths
from reacher.experiments import EXPERIMENTS, run_specs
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
        device = json.loads(path.read_text())["config"]["device"]  # part of the key: the one its run asked for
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
    record = json.loads(next((RESULTS / "quick" / "physical_async_ddpg").glob("seed*.json")).read_text())
    assert "schedule" not in record["config"]["hyperparameters"]
