"""The runner's Ray backend, on a local Ray instance: the same records as the process pool's."""

import subprocess
import sys

import pytest

from reacher.experiments import (
    Experiment, ExperimentError, load_records, read_record, run_experiments, run_specs, scores_table,
)
from reacher.profiles import get_profile

pytest.importorskip("ray")
pytestmark = pytest.mark.usefixtures("no_orphans")
DETERMINISTIC = ["reference_random", "reference_jacobian", "physical_inverse_model", "physical_ddpg",
                 "hybrid_forward_clean"]
"""Experiments whose smoke runs are the same numbers wherever they run on the CPU (one torch thread,
seeded); the last needs its pretraining's record and model first."""


def scores(records):
    return scores_table(records)[["experiment", "run", "test", "success_rate", "mean_steps", "mean_return"]]


def test_a_smoke_sweep_on_ray_gives_the_pools_scores_and_a_failure_names_its_run(tmp_path, monkeypatch):
    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path / "ray"))
    broken = Experiment("broken", "broken", "jacobian", env_id="reacher/NoSuchReacher-v0")
    with pytest.raises(ExperimentError, match=r"1 of 10 runs failed:\nbroken/seed0000-\w+\.json: .*NoSuchReacher"):
        run_experiments([broken, *DETERMINISTIC], "smoke", processes=2, backend="ray", progress=False)
    on_ray = {name: load_records(name, "smoke") for name in DETERMINISTIC}
    smoke = get_profile("smoke")
    assert all(len(on_ray[name]) == len(run_specs(name, smoke)) for name in DETERMINISTIC)
    # the driver wrote the pretraining's model beside its record, and the RL runs link that record
    (pretraining,) = run_specs("pretrain_forward_clean", smoke)
    assert pretraining.model_path().exists()
    assert {r.extra["representation"]["key"] for r in on_ray["hybrid_forward_clean"]} == {pretraining.key}

    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path / "pool"))
    in_pool = run_experiments(DETERMINISTIC, "smoke", processes=2, progress=False)
    assert scores(on_ray).equals(scores(in_pool))
    # a finished sweep is read back, not recomputed
    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path / "ray"))
    stamps = {name: [r.started for r in runs] for name, runs in on_ray.items()}
    again = run_experiments(DETERMINISTIC, "smoke", processes=2, backend="ray", progress=False)
    assert {name: [r.started for r in runs] for name, runs in again.items()} == stamps
    assert read_record(pretraining.path()).extra["errors"]


def test_bad_backend_arguments_are_clear_errors():
    with pytest.raises(ValueError, match=r"backend='dask'; expected one of \('pool', 'ray'\)"):
        run_experiments("reference_random", "smoke", backend="dask")
    with pytest.raises(ValueError, match=r"address='10.0.0.1:6379' is for backend='ray', not 'pool'"):
        run_experiments("reference_random", "smoke", address="10.0.0.1:6379")


def test_rays_agents_do_not_build_the_iri_parsers_of_jsonschema():
    """Ray's dashboard agent imports jsonschema's validators; with rfc3987-syntax installed (the
    format-nongpl extra of jsonschema 4.24 on), that import builds its parsers for 3 s on an idle
    machine, and on a busy one the raylet gave up waiting for its agent (environment.txt)."""
    loaded = subprocess.run([sys.executable, "-c", "import sys, ray._private.runtime_env.plugin_schema_manager; "
                             "print(sorted(m for m in sys.modules if m.startswith(('rfc3987_syntax', 'lark'))))"],
                            capture_output=True, text=True, check=True).stdout.strip()
    assert loaded == "[]"
