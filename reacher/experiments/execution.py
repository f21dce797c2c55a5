"""Computing one run: its training or pretraining, its tests, and the record that says how it was made."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from importlib import metadata
from typing import Any

import numpy as np

from reacher import paths
from reacher.paths import write_atomic
from reacher.experiments.catalogue import ENCODED, LEARNERS, PIXELS, PLANAR, SB3_LEARNERS
from reacher.experiments.runs import RunSpec, evaluation_seed
from reacher.profiles import StateModelConfig

CHECKPOINT_SECONDS = 120.0
"""Seconds between a training's checkpoints: what a killed run loses at most. A pixel run's replay
memory of frames makes its checkpoint tens of MB (0.8 GB before its frames were compressed); written
every 30 s it cost seconds each time."""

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


def execute_run(spec: RunSpec) -> dict[str, Any]:
    """Compute one run (training, then its tests) and return its record; nothing is written but
    the training's checkpoint."""
    import torch

    from reacher.learning.evaluation import best_constant_action, evaluate_policy
    from reacher.learning.policies import ConstantPolicy, JacobianPolicy, RandomPolicy

    config, seed = spec.config, spec.seed
    method, env_id = config["method"], config["env_id"]
    torch.set_num_threads(1)  # the pool gives each run its cores as processes, not as threads
    started = time.time()
    source = provenance(config["device"])  # the code as the run starts: edits made while it runs are not its
    learning, extra, env_kwargs = None, {}, {}
    untested = {"pretrain": _pretrain, "sb3_comparison": _compare_with_sb3}  # runs with no policy test of ours
    if method in untested:
        extra = untested[method](spec)
        return {"experiment": spec.experiment.name, "label": spec.experiment.label, "run": spec.index,
                "seed": seed, "key": spec.key, "profile": spec.profile, "config": config, **source,
                "started": started, "wall_time": time.time() - started, **extra, "tests": []}
    if "representation" in config:
        env_kwargs, extra["representation"] = _representation(spec)
    if method in LEARNERS:
        from reacher.learning.training import ActorPolicy

        result, extra["diagnostics"] = _train_and_diagnose(spec, env_kwargs)
        learning = result.record.to_dict(orient="list")
        extra["training_wall_time"] = result.wall_time
        policy = ActorPolicy(result.actor)
    elif method in SB3_LEARNERS:
        from reacher.learning.sb3_baseline import train_sb3

        model, record, extra["training_wall_time"] = train_sb3(method, env_id, config["steps"], seed, spec.checkpoint(),
                                                               False, config["device"], config["max_episode_steps"])
        learning = record.to_dict(orient="list")

        def policy(observation):  # its deterministic actions, on the environment's scale
            return model.predict(observation, deterministic=True)[0]
    elif method == "inverse_model":
        from reacher.learning.inverse_model import InverseModelPolicy, collect_random_transitions, train_inverse_model

        data = collect_random_transitions(env_id, config["data_episodes"], seed=seed)
        trained = time.time()
        model = train_inverse_model(data, config["batches"], config["batch_size"], seed=seed,
                                    device=config["device"], progress=False)
        extra.update(transitions=len(data), training_wall_time=time.time() - trained)
        policy = InverseModelPolicy(model)
    elif method == "random":
        policy = RandomPolicy(seed)
    elif method == "constant":
        action, _ = best_constant_action(config["grid"], config["grid_episodes"], seed=seed)
        extra["action"] = action.tolist()
        policy = ConstantPolicy(action)
    elif method == "jacobian":
        policy = JacobianPolicy()
    else:
        raise ValueError(f"unknown method {method!r} in run {spec}; expected one of "
                         f"{[*LEARNERS, *SB3_LEARNERS, 'inverse_model', 'random', 'constant', 'jacobian']}")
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
    return {"experiment": spec.experiment.name, "label": spec.experiment.label, "run": spec.index,
            "seed": seed, "key": spec.key, "profile": spec.profile, "config": config, **source,
            "started": started, "wall_time": time.time() - started, **extra, "learning": learning, "tests": tests}


def _pretrain(spec: RunSpec) -> dict[str, Any]:
    """A pretraining run: the memory (built once, shared by every model of its background), the
    model trained and written beside the record, its held-out errors and loss curve."""
    from reacher.representations import MemorySpec, RandomActionMemory, heldout_errors, pretrain, save_state_model

    config = spec.config
    memory = RandomActionMemory.load_or_build(MemorySpec(**config["memory"]), paths.memories_dir(),
                                              progress=False)
    model_config = StateModelConfig(**{k: tuple(v) if isinstance(v, list) else v
                                       for k, v in config["model_config"].items()})
    teacher = None
    if "teacher" in config:
        from reacher.representations import load_state_model

        (required,) = spec.requires
        teacher = load_state_model(required.model_path())
    result = pretrain(config["kind"], memory, config["batches"], seed=spec.seed, device=config["device"],
                      checkpoint=spec.checkpoint(), mean_removal=config["mean_removal"], config=model_config,
                      progress=False, teacher=teacher)
    save_state_model(result.model, spec.model_path())
    return {"model": spec.model_path().name, "training_wall_time": result.wall_time,
            "batches_per_second": result.batches_per_second, "memory": memory.spec.name,
            "errors": heldout_errors(result.model, memory), "losses": result.losses.to_dict(orient="list")}


def _compare_with_sb3(spec: RunSpec) -> dict[str, Any]:
    """Our DDPG and SB3's trained side by side (:func:`reacher.learning.sb3_baseline.compare_on_pendulum`):
    both learning curves and both test returns."""
    from reacher.learning.sb3_baseline import compare_on_pendulum

    curves, tests = compare_on_pendulum(spec.config["steps"], seed=spec.seed,
                                        test_episodes=spec.config["test_episodes"])
    return {"curves": curves.to_dict(orient="list"), "comparison": tests.to_dict(orient="list")}


def _representation(spec: RunSpec) -> tuple[dict[str, Any], dict[str, Any]]:
    """The environment arguments of a run on a state model, and the link to its pretraining's record."""
    (model,) = spec.requires
    if not model.path().exists():
        raise FileNotFoundError(f"{spec} learns on the model of {model}, which has no record yet; run "
                                f"{model.experiment.name} first (run_experiments orders it before)")
    record = json.loads(model.path().read_text())
    path = model.model_path()
    if not path.exists():
        raise FileNotFoundError(f"{model}'s record is there but its model {path.name} is not; "
                                f"rerun {model.experiment.name} with force=True")
    link = {"record": f"{model.experiment.name}/{model.filename}", "key": model.key, "errors": record["errors"],
            "training_wall_time": record["training_wall_time"], "batches_per_second": record["batches_per_second"],
            "final_losses": {name: values[-1] for name, values in record["losses"].items() if name != "batch"}}
    return {"model": str(path), "background_noise": spec.config["background_noise"],
            "device": spec.config["device"]}, link


def probe_observations(env_id: str, env_kwargs: dict, states: Any) -> Any:
    """The diagnostics' probe states as a run's actor sees them: the states themselves on the planar
    reacher, its frames on the pixel reacher, a state model's codes of its frames on the encoded
    one; None on the other environments (their arms have other kinematics)."""
    from reacher.learning.algorithms.diagnostics import probe_frames

    if env_id == PLANAR:
        return states
    if env_id == PIXELS:
        return probe_frames(states)
    if env_id == ENCODED:
        import torch

        from reacher.representations import load_state_model

        model = load_state_model(env_kwargs["model"], "cpu")
        with torch.no_grad():
            return model.encode(probe_frames(states, env_kwargs["background_noise"]))
    return None


def _train_and_diagnose(spec: RunSpec, env_kwargs: dict | None = None) -> tuple[Any, dict[str, Any]]:
    """Train a DDPG run in stages: up to its diagnostic step, then (where its protocol asks for
    ``curve_points``) at evenly spaced steps, then to its last step; after each stage its actor and
    critic are diagnosed (:func:`reacher.learning.algorithms.diagnostics.policy_diagnostics`, on
    the probe states as the actor observes them), and at the curve's points also tested on the first
    ``curve_episodes`` episodes of its test. Each stage goes on from the last one's checkpoint; the
    early stage keeps a checkpoint of its own until the run is written, so that a resumed run
    diagnoses the same early networks."""
    from reacher.learning.algorithms.diagnostics import PROBE_STATES, policy_diagnostics, probe_states
    from reacher.learning.checkpoints import load_checkpoint, save_checkpoint
    from reacher.learning.evaluation import evaluate_policy
    from reacher.learning.training import ActorPolicy, train

    config, env_kwargs = spec.config, env_kwargs or {}
    kwargs = {"seed": spec.seed, "device": config["device"], "progress": False, "env_kwargs": env_kwargs,
              "checkpoint_every": CHECKPOINT_SECONDS, **config["hyperparameters"]}
    checkpoint, early_checkpoint = spec.checkpoints()
    states = probe_states(config.get("probe_states", PROBE_STATES))
    observations = probe_observations(config["env_id"], env_kwargs, states)
    if observations is None:
        return train(config["method"], config["env_id"], steps=config["steps"], checkpoint=checkpoint, **kwargs), {}

    def diagnosed(result: Any) -> dict[str, Any]:
        return {"step": result.steps, **policy_diagnostics(result.actor, result.critic, states, observations)}

    early_steps = min(config["diagnostic_steps"], config["steps"])
    early = train(config["method"], config["env_id"], steps=early_steps, checkpoint=early_checkpoint, **kwargs)
    diagnostics: dict[str, Any] = {"early": diagnosed(early)}
    if not checkpoint.exists():
        save_checkpoint(checkpoint, load_checkpoint(early_checkpoint))
    points = config.get("curve_points", 0)
    progress = spec.curve_progress()
    curve = json.loads(progress.read_text()) if progress.exists() else []
    for step in [config["steps"] * (i + 1) // points for i in range(points - 1)] if points else []:
        if step <= early_steps or step in {point["step"] for point in curve}:
            continue
        stage = train(config["method"], config["env_id"], steps=step, checkpoint=checkpoint, **kwargs)
        test = evaluate_policy(ActorPolicy(stage.actor), config["env_id"], episodes=config["curve_episodes"],
                               seed=evaluation_seed(spec.seed, 0), **env_kwargs)
        order = np.argsort(test.env_index, kind="stable")
        curve.append({**diagnosed(stage), "test_seed": evaluation_seed(spec.seed, 0), "episodes": test.episodes,
                      "success_rate": test.success_rate, "mean_steps": test.mean_steps,
                      "training_wall_time": stage.wall_time,
                      "episode_steps": [int(n) for n in np.asarray(test.lengths)[order]],
                      "episode_successes": [bool(x) for x in np.asarray(test.successes)[order]]})
        write_atomic(progress, json.dumps(curve))  # before the next stage moves the checkpoint past this point
    result = train(config["method"], config["env_id"], steps=config["steps"], checkpoint=checkpoint, **kwargs)
    diagnostics["final"] = diagnosed(result)
    if points:
        diagnostics["curve"] = curve
    return result, diagnostics


def compute_and_save(spec: RunSpec) -> str:
    """A pool or Ray task: compute the run, write its record atomically, drop its checkpoints."""
    record = execute_run(spec)
    path = spec.path()
    write_atomic(path, json.dumps(record, indent=1) + "\n")
    for progress in spec.progress_files():
        progress.unlink(missing_ok=True)
    return str(path)
