"""Computing one run: its method's training or pretraining, its tests, and the record that says how it was made."""

from __future__ import annotations

import dataclasses
import os
import platform
import subprocess
import time
from importlib import metadata
from typing import Any

import numpy as np

from reacher import paths
from reacher.experiments.methods import evaluation_seed, method_of
from reacher.experiments.records import RunRecord, read_record, write_record
from reacher.experiments.runs import RunSpec

PACKAGES = ("torch", "numpy", "gymnasium", "dartpy", "pandas", "stable_baselines3", "reacher")
"""Whose versions a record names."""

def provenance(device: str) -> dict[str, Any]:
    """Package versions, git commit, device and machine of the process that computes a run."""
    versions = {}
    for package in PACKAGES:
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    versions["python"] = platform.python_version()
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=paths.ROOT, capture_output=True, text=True,
                                timeout=10).stdout.strip() or None
        # the code, not the outputs: a forced rerun rewrites committed records, which is no change of the code
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":!results",
                                     ":!figures"], cwd=paths.ROOT, capture_output=True, text=True,
                                    timeout=10).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        commit, dirty = None, None
    return {"versions": versions, "git_commit": commit, "git_dirty": dirty, "device": device,
            "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform()}}


def execute_run(spec: RunSpec) -> RunRecord:
    """Compute one run (its method's :meth:`~reacher.experiments.methods.Method.execute`, then its
    tests) and return its record; nothing is written but the training's checkpoint. Its fields keep
    the order the records have always had: the method's extra fields before its learning record."""
    import torch

    from reacher.learning.evaluation import evaluate_policy

    config, seed = spec.config, spec.seed
    method, env_id = method_of(config["method"]), config["env_id"]
    torch.set_num_threads(1)  # the pool gives each run its cores as processes, not as threads
    started = time.time()
    source = provenance(config["device"])  # the code as the run starts: edits made while it runs are not its
    extra, env_kwargs = {}, {}
    if not method.tested:  # runs with no policy test of ours: what the method computed is the record
        extra = method.execute(spec).extra
        return RunRecord.from_dict({"experiment": spec.experiment.name, "label": spec.experiment.label,
                                    "run": spec.index, "seed": seed, "key": spec.key, "profile": spec.profile,
                                    "config": config, **source, "started": started,
                                    "wall_time": time.time() - started, **extra, "tests": []})
    if "representation" in config:
        env_kwargs, extra["representation"] = _representation(spec)
    execution = method.execute(spec, env_kwargs)
    extra.update(execution.extra)
    learning, policy = execution.learning, execution.policy
    tests = []
    for test in range(config["tests"]):
        evaluation = evaluate_policy(policy, env_id, episodes=config["test_episodes"], seed=evaluation_seed(seed, test),
                                     **env_kwargs)
        # each episode's steps too (in the order of its sub-environments' seeds), so that any other
        # success threshold can be computed from the record later
        order = np.argsort(evaluation.env_index, kind="stable")
        tests.append({"test": test, "test_seed": evaluation_seed(seed, test), "episodes": evaluation.episodes,
                      "success_rate": evaluation.success_rate, "mean_steps": evaluation.mean_steps,
                      "mean_return": evaluation.mean_return,
                      "episode_steps": [int(n) for n in np.asarray(evaluation.lengths)[order]],
                      "episode_successes": [bool(x) for x in np.asarray(evaluation.successes)[order]]})
    return RunRecord.from_dict({"experiment": spec.experiment.name, "label": spec.experiment.label, "run": spec.index,
                                "seed": seed, "key": spec.key, "profile": spec.profile, "config": config, **source,
                                "started": started, "wall_time": time.time() - started, **extra,
                                "learning": learning, "tests": tests})


def _representation(spec: RunSpec) -> tuple[dict[str, Any], dict[str, Any]]:
    """The environment arguments of a run on a state model, and the link to its pretraining's record."""
    (model,) = spec.requires
    if not model.path().exists():
        raise FileNotFoundError(f"{spec} learns on the model of {model}, which has no record yet; run "
                                f"{model.experiment.name} first (run_experiments orders it before)")
    record = read_record(model.path())
    path = model.model_path()
    if not path.exists():
        raise FileNotFoundError(f"{model}'s record is there but its model {path.name} is not; "
                                f"rerun {model.experiment.name} with force=True")
    link = {"record": f"{model.experiment.name}/{model.filename}", "key": model.key, "errors": record.extra["errors"],
            "training_wall_time": record.training_wall_time,
            "batches_per_second": record.extra["batches_per_second"],
            "final_losses": {name: values[-1] for name, values in record.extra["losses"].items() if name != "batch"}}
    return {"model": str(path), "background_noise": spec.config["background_noise"],
            "device": spec.config["device"]}, link


def compute_and_save(spec: RunSpec) -> RunRecord:
    """A pool or Ray task: compute the run, write its record atomically (:func:`write_record`), drop
    its checkpoints, and return the record (its ``path`` the file written)."""
    record = dataclasses.replace(execute_run(spec), path=spec.path())
    write_record(record.path, record)
    for progress in spec.progress_files():
        progress.unlink(missing_ok=True)
    return record
