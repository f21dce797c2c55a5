"""One object per kind of method (reacher/experiments/methods.py): every experiment's method has one,
and a method of one's own runs end to end with no other file edited."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from reacher.experiments import EXPERIMENTS, METHODS, PLANAR, Experiment, Method, execute_run, run_specs
from reacher.experiments.execution import compute_and_save
from reacher.experiments.records import read_record
from reacher.experiments.methods import DDPGMethod, Execution
from reacher.experiments.runs import devices_for, files_of
from reacher.learning.algorithms import ALGORITHMS
from reacher.learning.policies import ConstantPolicy
from reacher.profiles import Profile, get_profile

SMOKE = get_profile("smoke")


def test_every_experiments_method_has_one_object_that_says_its_unit_devices_and_cores():
    assert {declared.method for declared in EXPERIMENTS.values()} <= set(METHODS)
    assert all(isinstance(METHODS[name], DDPGMethod) and METHODS[name].algorithm is ALGORITHMS[name]
               for name in ALGORITHMS)
    for name, declared in EXPERIMENTS.items():
        method, spec = METHODS[declared.method], run_specs(name, SMOKE)[0]
        assert method.name == declared.method and method.unit in ("step", "batch", "run")
        # the cost estimate counts the unit by the protocol's field (a run counts itself)
        assert isinstance(spec.config[method.unit_field], int) if method.unit_field else method.unit == "run", name
        assert "cpu" in devices_for(declared.method, spec.config.get("hyperparameters", {})) and spec.cores >= 1
    assert METHODS["random"].devices({}) == ("cpu",) and METHODS["inverse_model"].devices({}) == ("cpu", "cuda")
    assert METHODS["pretrain"].writes_model and not METHODS["pretrain"].tested
    assert files_of(run_specs("pretrain_internal_clean", SMOKE)[0])[0].name.endswith(".model.pt")


class FixedActionMethod(Method):
    """A toy method: it "learns" the constant action its protocol names, and is tested as any policy."""

    def protocol(self, experiment: Any, profile: Profile) -> dict[str, Any]:
        return {"runs": 2, "tests": 1, "test_episodes": profile.test_episodes, "action": [1.0, 0.37]}

    def execute(self, spec: Any, env_kwargs: dict[str, Any] | None = None) -> Execution:
        action = np.asarray(spec.config["action"])
        return Execution({"action": action.tolist()}, {"episode": [0], "return": [0.0]}, ConstantPolicy(action))


def test_a_method_of_ones_own_runs_end_to_end_as_an_entry_of_the_registry(tmp_path, monkeypatch):
    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    monkeypatch.setitem(METHODS, "fixed_action", FixedActionMethod("fixed_action"))
    declared = Experiment("toy_fixed_action", "fixed action (a test's)", "fixed_action")
    specs = run_specs(declared, SMOKE, device="cuda")  # the CPU only, as Method says by default
    assert [s.seed for s in specs] == [SMOKE.seed, SMOKE.seed + 1] and specs[0].config["device"] == "cpu"
    assert specs[0].cores == 1 and files_of(specs[0]) == [specs[0].path()]
    record = execute_run(specs[0])
    assert record.config == {"method": "fixed_action", "env_id": PLANAR, "device": "cpu", "tests": 1,
                              "test_episodes": SMOKE.test_episodes, "action": [1.0, 0.37]}
    assert record.extra == {"action": [1.0, 0.37]} and record.learning == {"episode": [0], "return": [0.0]}
    (test,) = record.tests
    assert test.episodes == len(test.episode_steps) == SMOKE.test_episodes and 0 <= test.success_rate <= 1
    saved = compute_and_save(specs[1])
    assert json.loads(specs[1].path().read_text())["key"] == specs[1].key and saved.path == specs[1].path()
    assert read_record(specs[1].path()) == saved and saved.key == specs[1].key
    with pytest.raises(ValueError, match=r"unknown method 'no_such_method'; expected one of \['ddpg'"):
        run_specs(Experiment("toy_unknown", "unknown", "no_such_method"), SMOKE)


def test_every_experiments_section_has_the_notebook_that_shows_it():
    """The protocol-cost tables name each row's notebook from its section; a section left out of
    the map once fell back silently to notebook 04 (6.3's pixel learner and its ablation)."""
    from reacher.experiments import EXPERIMENTS
    from reacher.experiments.cost import SECTION_NOTEBOOKS

    assert {e.thesis_section for e in EXPERIMENTS.values()} <= set(SECTION_NOTEBOOKS)
    assert SECTION_NOTEBOOKS["6.3, beyond the thesis"] == SECTION_NOTEBOOKS["6.3, ablation"] == "06"
    assert SECTION_NOTEBOOKS["6.2, beyond the thesis"] == "05"


def test_each_rung_of_the_budget_ladder_runs_its_own_budgets_on_its_own_model():
    """Rung r's pretraining takes ``ladder_batches[r]``, its runs ``ladder_steps[r]`` steps on that
    pretraining's models, each model serving ``ladder_runs`` runs in turn; a ladder of the wrong
    length is refused by name."""
    from reacher.profiles import LADDER_RUNGS, get_profile

    for name in ("quick", "full"):
        profile = get_profile(name)
        for rung in range(LADDER_RUNGS):
            models = run_specs(f"ladder_pretrain_{rung}", profile)
            runs = run_specs(f"ladder_{rung}", profile)
            assert all(m.config["batches"] == profile.ladder_batches[rung] for m in models)
            assert all(r.config["steps"] == profile.ladder_steps[rung] for r in runs)
            assert len(runs) == len(models) * profile.ladder_runs
            assert [r.config["representation"]["key"] for r in runs] == [
                m.key for m in models for _ in range(profile.ladder_runs)]
    with pytest.raises(ValueError, match="ladder_steps=.*expected 3 positive ints"):
        get_profile("quick", ladder_steps=[100_000, 200_000])
    with pytest.raises(ValueError, match=r"ladder_batches=\(3000, True, 30000\); expected 3 positive ints"):
        get_profile("quick", ladder_batches=[3000, True, 30_000])
