"""The thesis' experiments, each declared once, and the runner that computes their missing runs.

An :class:`Experiment` says what one row of a thesis table trains and tests, on which
environment; its protocol (runs, steps, tests) comes from the profile. One *run* is one seed of
one configuration; its raw record is a JSON file under ``results/<profile>/<experiment>/``, named
after the seed and a hash of the configuration, so that a changed protocol never reuses a stale
run. ::

    run_experiments(["physical_ddpg", "physical_async_ddpg"], "quick")   # only what is missing
    records = load_records("physical_ddpg", "quick")

or from a shell, ``python -m reacher.experiments run physical_ddpg --profile quick``.

Runs go to a pool of spawned processes, one per core by default; a run of a parallel variant in
worker processes asks for as many cores as it has workers (at most the pool's) and runs when they
are free, one in the lockstep schedule takes one core like any other run. Each
finished run is written atomically at once; a training in progress checkpoints under
``checkpoints/`` beside the records, so a sweep that is interrupted (Ctrl-C, a killed process, a
lost machine) and started again resumes the runs it was in and reruns nothing finished, unless
``force``. A run that fails does not stop the others; the failures are raised together at the end.
"""

from __future__ import annotations

import argparse
import concurrent.futures as futures
import dataclasses
import hashlib
import json
import math
import multiprocessing
import os
import platform
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from reacher import paths
from reacher.profiles import Profile, StateModelConfig, get_hyperparameters, get_profile, key_hyperparameters
from reacher.reporting import write_atomic

PLANAR, DART, MUJOCO = "reacher/PlanarReacher-v0", "reacher/DartReacher-v0", "Reacher-v5"
ENCODED = "reacher/EncodedPlanarReacher-v0"
DDPG_VARIANTS = ("ddpg", "distributed_ddpg", "async_ddpg")
PARALLEL_VARIANTS = DDPG_VARIANTS[1:]
LEARNERS = (*DDPG_VARIANTS, "drq_ddpg")
"""The thesis' three variants, and beyond it the baseline with random-shift augmentation (6.3)."""
PACKAGES = ("torch", "numpy", "gymnasium", "dartpy", "pandas", "stable_baselines3", "reacher")


BUDGETS = {"training": ("training_runs", "training_steps", "training_workers"),
           "physical": ("physical_runs", "physical_steps", "training_workers"),
           "ablation": ("ablation_runs", "ablation_steps", "ablation_workers"),
           "mujoco": ("mujoco_runs", "mujoco_steps", "training_workers"),
           "hybrid": ("hybrid_runs", "hybrid_steps", "training_workers"),
           "endtoend": ("endtoend_runs", "endtoend_steps", "training_workers")}
"""The profile fields (runs, steps, workers) of each budget a DDPG experiment can ask for."""


@dataclass(frozen=True)
class Experiment:
    """One row of a thesis table: what it trains (``method``), on which environment."""

    name: str
    """Folder of its records, and its key in :data:`EXPERIMENTS`."""
    label: str
    """Its row in the table (the thesis' wording where it has a row)."""
    method: str
    """``"ddpg"``, ``"distributed_ddpg"``, ``"async_ddpg"``, ``"inverse_model"``, ``"pretrain"`` (a
    state model of thesis 6.2), ``"sb3_comparison"`` (our baseline and SB3's side by side), or a
    reference policy: ``"random"``, ``"constant"``, ``"jacobian"``."""
    env_id: str = PLANAR
    thesis_section: str = "6.1"
    hyperparameters: tuple[tuple[str, Any], ...] = ()
    """A DDPG variant's hyperparameters that differ from :class:`reacher.profiles.Hyperparameters`."""
    budget: str = "physical"
    """A DDPG variant's runs, steps and workers: a key of :data:`BUDGETS`."""
    state_model: tuple[tuple[str, Any], ...] = ()
    """A pretraining's model: ``kind``, ``background_noise`` and ``mean_removal``."""
    representation: str = ""
    """A DDPG variant on ``ENCODED``: the pretraining experiment whose models it observes through.
    Its run ``i`` uses that experiment's run ``i // hybrid_runs`` (each model serves that many RL runs)."""
    teacher: str = ""
    """A pretraining that learns another model's codes (thesis 6.3's pixel forward model): the
    pretraining experiment whose run ``i`` is run ``i``'s frozen teacher."""

    def protocol(self, profile: Profile) -> dict[str, Any]:
        """The numbers of one run of this experiment under ``profile`` (all that its result depends on)."""
        if self.method in LEARNERS:
            runs, steps, workers = (getattr(profile, field) for field in BUDGETS[self.budget])
            test_episodes = profile.endtoend_test_episodes if self.budget == "endtoend" else profile.test_episodes
            protocol = {"runs": runs, "steps": steps, "tests": 1, "test_episodes": test_episodes,
                        "diagnostic_steps": profile.diagnostic_steps}
            overrides = dict(self.hyperparameters)
            if self.method in PARALLEL_VARIANTS:
                protocol["workers"] = overrides["workers"] = workers
                overrides.setdefault("schedule", profile.parallel_schedule)
            # every hyperparameter, so that changed defaults never reuse a stale run (those added
            # since the first records only where they differ from their default: the old keys stay)
            protocol["hyperparameters"] = key_hyperparameters(get_hyperparameters(**overrides))
            if self.representation:
                protocol["runs"] = runs * profile.pretrain_runs
                protocol["background_noise"] = dict(EXPERIMENTS[self.representation].state_model)["background_noise"]
            return protocol
        if self.method == "pretrain":
            model = dict(self.state_model)
            env = model.pop("env", "planar")
            memory = {"episodes": profile.memory_episodes, "heldout_episodes": profile.memory_heldout_episodes,
                      "steps": 1000, "seed": profile.seed, "background_noise": model["background_noise"]}
            if env != "planar":  # named only where it is not the planar reacher: 6.2's keys stay as they were
                memory.update(env=env, episodes=profile.dart_memory_episodes)
            return {"runs": profile.pretrain_runs, **model, "batches": profile.pretrain_batches, "memory": memory,
                    "model_config": dataclasses.asdict(StateModelConfig())}
        if self.method == "inverse_model":
            dart = self.env_id == DART
            return {"runs": 1 if dart else profile.inverse_runs, "data_episodes": profile.inverse_episodes,
                    "batches": profile.inverse_batches, "batch_size": profile.inverse_batch_size,
                    "tests": profile.dart_inverse_tests if dart else profile.inverse_tests,
                    "test_episodes": profile.dart_test_episodes if dart else profile.test_episodes}
        if self.method == "sb3_comparison":
            from reacher.sb3_baseline import PENDULUM_HYPERPARAMETERS, PENDULUM_TEST_EPISODES

            return {"runs": 1, "steps": profile.pendulum_steps, "test_episodes": PENDULUM_TEST_EPISODES,
                    "hyperparameters": PENDULUM_HYPERPARAMETERS}
        protocol = {"runs": 1, "tests": profile.inverse_tests, "test_episodes": profile.test_episodes}
        if self.method == "constant":
            protocol.update(grid=profile.constant_action_grid, grid_episodes=profile.constant_action_episodes)
        return protocol


EXPERIMENTS: dict[str, Experiment] = {e.name: e for e in [
    # tab:experimentsPhysicalStates, in the thesis' order, then the reference policies (docs/design.md §5)
    Experiment("physical_inverse_model", "inverse model", "inverse_model"),
    Experiment("physical_ddpg", "DDPG baseline", "ddpg"),
    Experiment("physical_distributed_ddpg", "distributed DDPG", "distributed_ddpg"),
    Experiment("physical_async_ddpg", "asynchronous DDPG", "async_ddpg"),
    Experiment("physical_inverse_model_dart", "inverse model, Dart", "inverse_model", DART),
    # the parallel variants in the lockstep schedule beside the rows above (the same protocol otherwise)
    Experiment("physical_distributed_ddpg_lockstep", "distributed DDPG, lockstep", "distributed_ddpg",
               thesis_section="6.1, schedules", hyperparameters=(("schedule", "lockstep"),)),
    Experiment("physical_async_ddpg_lockstep", "asynchronous DDPG, lockstep", "async_ddpg",
               thesis_section="6.1, schedules", hyperparameters=(("schedule", "lockstep"),)),
    Experiment("reference_random", "uniformly random policy", "random"),
    Experiment("reference_constant", "best constant action", "constant"),
    Experiment("reference_jacobian", "Jacobian controller", "jacobian"),
    # notebook 03's learning curves: one run of each variant (thesis 5.3)
    Experiment("training_ddpg", "DDPG baseline", "ddpg", thesis_section="5.3", budget="training"),
    Experiment("training_distributed_ddpg", "distributed DDPG", "distributed_ddpg", thesis_section="5.3", budget="training"),
    Experiment("training_async_ddpg", "asynchronous DDPG", "async_ddpg", thesis_section="5.3", budget="training"),
    # the external checks (docs/design.md §5): our baseline beside Stable-Baselines3's on Pendulum-v1, and
    # on Gymnasium's MuJoCo reacher, free software now
    Experiment("pendulum_sb3_check", "our DDPG and Stable-Baselines3's, Pendulum-v1", "sb3_comparison", "Pendulum-v1",
               "5.3, external check"),
    Experiment("mujoco_reacher_ddpg", "DDPG baseline, MuJoCo Reacher-v5", "ddpg", MUJOCO, "5.3, external check",
               budget="mujoco"),
]}

STATE_MODELS: dict[str, tuple[str, str, str, bool, bool]] = {
    # tab:experimentsHybrid's rows in the thesis' order:
    # name → (experiment, background enabled, model kind, background noise, mean removal)
    "internal_background": ("internal model", "yes", "internal", True, False),
    "internal_clean": ("internal model", "no", "internal", False, False),
    "autoencoder_background": ("autoencoder w. physical states", "yes", "autoencoder", True, False),
    "autoencoder_clean": ("autoencoder w. physical states", "no", "autoencoder", False, False),
    "autoencoder_background_mean": ("autoencoder w. physical states", "yes (mean removal)", "autoencoder", True, True),
    "forward_background": ("forward model w. physical states", "yes", "forward", True, False),
    "forward_clean": ("forward model w. physical states", "no", "forward", False, False),
}
"""Thesis 6.2's state models: each is pretrained (``pretrain_<name>``) and the DDPG baseline learns
on its output (``hybrid_<name>``); their label is "<experiment>, background <enabled>"."""
for _name, (_experiment, _enabled, _kind, _background, _mean) in STATE_MODELS.items():
    _label = f"{_experiment}, background {_enabled}"
    EXPERIMENTS[f"pretrain_{_name}"] = Experiment(
        f"pretrain_{_name}", _label, "pretrain", thesis_section="6.2, pretraining",
        state_model=(("kind", _kind), ("background_noise", _background), ("mean_removal", _mean)))
    EXPERIMENTS[f"hybrid_{_name}"] = Experiment(
        f"hybrid_{_name}", _label, "ddpg", ENCODED, "6.2", budget="hybrid", representation=f"pretrain_{_name}")

PIXEL_MODELS: dict[str, tuple[str, str, bool, str, str]] = {
    # tab:rawScoresPixels' row first: name → (label, model kind, mean removal, memory's reacher, teacher)
    "autoencoder": ("full autoencoder", "pixel_autoencoder", True, "planar", ""),
    "autoencoder_dart": ("full autoencoder, Dart", "pixel_autoencoder", True, "dart", ""),
    "vae": ("variational autoencoder", "vae", True, "planar", ""),
    "inverse": ("inverse model on pixels", "pixel_inverse", False, "planar", ""),
    "forward": ("forward model on the full autoencoder's code", "pixel_forward", False, "planar", "autoencoder"),
}
"""Thesis 6.3's pixel-only models (no physical state in their training): each is pretrained
(``pretrain_pixels_<name>``) on the planar reacher's random-action memory without background
(the one of 6.2's clean rows) or, for the Dart autoencoder, on a Dart memory of colour frames; the
DDPG baseline learns on each planar model's code (``pixels_<name>``); the Dart autoencoder is
pretrained for fig:fullAutoencoderPrediction only, as in the thesis."""
for _name, (_label, _kind, _mean, _env, _teacher) in PIXEL_MODELS.items():
    _model = (("kind", _kind), ("background_noise", False), ("mean_removal", _mean)) + ((("env", _env),) if _env != "planar" else ())
    EXPERIMENTS[f"pretrain_pixels_{_name}"] = Experiment(
        f"pretrain_pixels_{_name}", _label, "pretrain", thesis_section="6.3, pretraining", state_model=_model,
        teacher=f"pretrain_pixels_{_teacher}" if _teacher else "")
    if _env == "planar":
        EXPERIMENTS[f"pixels_{_name}"] = Experiment(
            f"pixels_{_name}", _label, "ddpg", ENCODED, "6.3", budget="hybrid", representation=f"pretrain_pixels_{_name}")

PIXELS = "reacher/PixelPlanarReacher-v0"
ENDTOEND: dict[str, str] = {
    "async_ddpg": "end-to-end asynchronous DDPG", "distributed_ddpg": "end-to-end distributed DDPG",
    "ddpg": "end-to-end DDPG baseline", "drq_ddpg": "end-to-end DDPG baseline, random shifts (DrQ)",
}
"""Thesis 6.3's end-to-end rows: each variant learns on ``PIXELS`` (the planar reacher observing
its grey frames only) with two conv layers in front of actor and critic
(:class:`reacher.models.ConvFront`); the last row is beyond the thesis."""
for _method, _label in ENDTOEND.items():
    EXPERIMENTS[f"endtoend_{_method}"] = Experiment(f"endtoend_{_method}", _label, _method, PIXELS, "6.3",
                                                    budget="endtoend")

ABLATION_BASE: dict[str, Any] = {"actor_output": "tanh", "stored_action": "clipped", "ou_reset": "zero", "ou_dt": 0.01,
                                 "actor_delay_steps": 0}
"""The parallel variants' settings as wave 1 landed them: the cell every other cell changes."""
ABLATION_CELLS: dict[str, tuple[str, dict[str, Any]]] = {
    "landed": ("as landed (tanh, clipped action stored, OU from 0)", {}),
    "unclipped": ("unclipped action stored", {"stored_action": "unclipped"}),
    "linear": ("linear output, unclipped action stored", {"actor_output": "linear", "stored_action": "unclipped"}),
    "ou_random": ("OU started from N(0, σ²)", {"ou_reset": "random"}),
    "ou_fast": ("OU with dt = 1 (decorrelated in ≈ 7 steps)", {"ou_dt": 1.0}),
    "critic_first": ("actor waits 10 000 steps", {"actor_delay_steps": 10_000}),
    "critic_alone": ("critic alone (the actor never moves)", {"actor_delay_steps": 10**9}),
    "keras_rl": ("keras-rl (unclipped stored, OU from N(0, σ²))", {"stored_action": "unclipped", "ou_reset": "random"}),
}
"""The ablation of the corner policies: cell → (label, what it changes in :data:`ABLATION_BASE`).
Every cell names all the ablated settings, so a change of the defaults never changes a cell."""
ABLATION_BASELINE_CELLS = ("landed", "keras_rl", "critic_alone")
"""The cells in which the DDPG baseline runs too, as the yardstick at the same budget."""

for _variant in DDPG_VARIANTS:
    for _cell, (_label, _changes) in ABLATION_CELLS.items():
        if _variant != "ddpg" or _cell in ABLATION_BASELINE_CELLS:
            EXPERIMENTS[f"ablation_{_variant}_{_cell}"] = Experiment(
                f"ablation_{_variant}_{_cell}", _label, _variant, thesis_section="6.1, ablation",
                hyperparameters=tuple({**ABLATION_BASE, **_changes}.items()), budget="ablation")


@dataclass(frozen=True)
class RunSpec:
    """One run: an experiment, its index among the experiment's runs, its seed and its protocol."""

    experiment: Experiment
    index: int
    seed: int
    config: dict = field(hash=False)
    requires: tuple[RunSpec, ...] = field(default=(), hash=False)
    """Runs whose records this one needs first (a DDPG run on a state model: its pretraining)."""

    @property
    def key(self) -> str:
        text = json.dumps({"experiment": self.experiment.name, "seed": self.seed, **self.config}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:10]

    @property
    def filename(self) -> str:
        return f"seed{self.seed:04d}-{self.key}.json"

    @property
    def lockstep(self) -> bool:
        """Whether the run is a parallel variant's in the lockstep schedule (one process)."""
        return self.config.get("hyperparameters", {}).get("schedule") == "lockstep"

    @property
    def cores(self) -> int:
        """Cores the run keeps busy: one, or one per worker of a parallel variant in worker processes."""
        return 1 if self.lockstep else int(self.config.get("workers", 1))

    def path(self, profile: str) -> Path:
        return paths.results_dir(profile) / self.experiment.name / self.filename

    def checkpoint(self, profile: str, stage: str = "") -> Path:
        """Where the training in progress is kept; ``stage="early"``: the one that stops at the
        diagnostic step."""
        name = self.filename.replace(".json", f"-{stage}.pt" if stage else ".pt")
        return paths.results_dir(profile) / self.experiment.name / "checkpoints" / name

    def checkpoints(self, profile: str) -> list[Path]:
        return [self.checkpoint(profile), self.checkpoint(profile, "early")]

    def model_path(self, profile: str) -> Path:
        """Where a pretraining run keeps its trained model, beside its record."""
        return self.path(profile).with_suffix(".model.pt")

    def __str__(self) -> str:
        return f"{self.experiment.name}/{self.filename}"


def experiment(name: str | Experiment) -> Experiment:
    """The declared experiment ``name`` (an :class:`Experiment` of one's own passes through)."""
    if isinstance(name, Experiment):
        return name
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}; expected one of {sorted(EXPERIMENTS)}")
    return EXPERIMENTS[name]


def run_specs(name: str | Experiment, profile: Profile, device: str = "cpu") -> list[RunSpec]:
    """The runs of experiment ``name`` under ``profile``: run ``i`` has seed ``profile.seed + i``."""
    declared = experiment(name)
    protocol = declared.protocol(profile)
    runs = protocol.pop("runs")
    # the parallel variants' worker processes update shared CPU memory and the reference policies
    # need no device: their runs are the same whatever device is asked for
    lockstep = protocol.get("hyperparameters", {}).get("schedule") == "lockstep"
    if declared.method not in ("ddpg", "drq_ddpg", "inverse_model", "pretrain") and not lockstep:
        device = "cpu"
    config = {"method": declared.method, "env_id": declared.env_id, "device": device, **protocol}
    if declared.teacher:  # run i learns the codes of the teacher's run i
        teachers = run_specs(declared.teacher, profile, device)
        return [RunSpec(declared, i, profile.seed + i,
                        {**config, "teacher": {"experiment": t.experiment.name, "seed": t.seed, "key": t.key}}, (t,))
                for i, t in zip(range(runs), teachers)]
    if not declared.representation:
        return [RunSpec(declared, i, profile.seed + i, config) for i in range(runs)]
    # a run on a state model names its pretraining's key, so that a retrained model is a new run
    models = run_specs(declared.representation, profile, device)
    specs = []
    for i in range(runs):
        model = models[i // profile.hybrid_runs]
        link = {"experiment": model.experiment.name, "seed": model.seed, "key": model.key}
        specs.append(RunSpec(declared, i, profile.seed + i, {**config, "representation": link}, (model,)))
    return specs


def evaluation_seed(run_seed: int, test: int) -> int:
    """Seed of test ``test`` of the run with ``run_seed``: tests never share episodes with each
    other, with other runs, or with the training (whose seeds are small)."""
    return 1_000_000 + 10_000 * run_seed + 1000 * test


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
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=paths.ROOT,
                                    capture_output=True, text=True, timeout=10).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        commit, dirty = None, None
    return {"versions": versions, "git_commit": commit, "git_dirty": dirty, "device": device,
            "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform()}}


def execute_run(spec: RunSpec, profile: str) -> dict[str, Any]:
    """Compute one run (training, then its tests) and return its record; nothing is written but
    the training's checkpoint."""
    import torch

    from reacher.evaluation import best_constant_action, evaluate_policy
    from reacher.policies import ConstantPolicy, JacobianPolicy, RandomPolicy

    config, seed = spec.config, spec.seed
    method, env_id = config["method"], config["env_id"]
    torch.set_num_threads(1)  # the pool gives each run its cores as processes, not as threads
    started = time.time()
    source = provenance(config["device"])  # the code as the run starts: edits made while it runs are not its
    learning, extra, env_kwargs = None, {}, {}
    untested = {"pretrain": _pretrain, "sb3_comparison": _compare_with_sb3}  # runs with no policy test of ours
    if method in untested:
        extra = untested[method](spec, profile)
        return {"experiment": spec.experiment.name, "label": spec.experiment.label, "run": spec.index,
                "seed": seed, "key": spec.key, "profile": profile, "config": config, **source,
                "started": started, "wall_time": time.time() - started, **extra, "tests": []}
    if "representation" in config:
        env_kwargs, extra["representation"] = _representation(spec, profile)
    if method in LEARNERS:
        from reacher.training import ActorPolicy

        result, extra["diagnostics"] = _train_and_diagnose(spec, profile, env_kwargs)
        learning = result.record.to_dict(orient="list")
        extra["training_wall_time"] = result.wall_time
        policy = ActorPolicy(result.actor)
    elif method == "inverse_model":
        from reacher.inverse_model import InverseModelPolicy, collect_random_transitions, train_inverse_model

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
                         f"{[*LEARNERS, 'inverse_model', 'random', 'constant', 'jacobian']}")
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
            "seed": seed, "key": spec.key, "profile": profile, "config": config, **source,
            "started": started, "wall_time": time.time() - started, **extra, "learning": learning, "tests": tests}


def _pretrain(spec: RunSpec, profile: str) -> dict[str, Any]:
    """A pretraining run: the memory (built once, shared by every model of its background), the
    model trained and written beside the record, its held-out errors and loss curve."""
    from reacher.representations import MemorySpec, RandomActionMemory, heldout_errors, pretrain, save_state_model

    config = spec.config
    memory = RandomActionMemory.load_or_build(MemorySpec(**config["memory"]), paths.results_dir(profile) / "memories",
                                              progress=False)
    model_config = StateModelConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in config["model_config"].items()})
    teacher = None
    if "teacher" in config:
        from reacher.representations import load_state_model

        (required,) = spec.requires
        teacher = load_state_model(required.model_path(profile))
    result = pretrain(config["kind"], memory, config["batches"], seed=spec.seed, device=config["device"],
                      checkpoint=spec.checkpoint(profile), mean_removal=config["mean_removal"], config=model_config,
                      progress=False, teacher=teacher)
    save_state_model(result.model, spec.model_path(profile))
    return {"model": spec.model_path(profile).name, "training_wall_time": result.wall_time,
            "batches_per_second": result.batches_per_second, "memory": memory.spec.name,
            "errors": heldout_errors(result.model, memory), "losses": result.losses.to_dict(orient="list")}


def _compare_with_sb3(spec: RunSpec, profile: str) -> dict[str, Any]:
    """Our DDPG and SB3's trained side by side (:func:`reacher.sb3_baseline.compare_on_pendulum`):
    both learning curves and both test returns."""
    from reacher.sb3_baseline import compare_on_pendulum

    curves, tests = compare_on_pendulum(spec.config["steps"], seed=spec.seed, test_episodes=spec.config["test_episodes"])
    return {"curves": curves.to_dict(orient="list"), "comparison": tests.to_dict(orient="list")}


def _representation(spec: RunSpec, profile: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The environment arguments of a run on a state model, and the link to its pretraining's record."""
    (model,) = spec.requires
    record = json.loads(model.path(profile).read_text())
    path = model.model_path(profile)
    if not path.exists():
        raise FileNotFoundError(f"{model}'s record is there but its model {path.name} is not; "
                                f"rerun {model.experiment.name} with force=True")
    link = {"record": f"{model.experiment.name}/{model.filename}", "key": model.key, "errors": record["errors"],
            "training_wall_time": record["training_wall_time"], "batches_per_second": record["batches_per_second"],
            "final_losses": {name: values[-1] for name, values in record["losses"].items() if name != "batch"}}
    return {"model": str(path), "background_noise": spec.config["background_noise"], "device": spec.config["device"]}, link


def _train_and_diagnose(spec: RunSpec, profile: str, env_kwargs: dict | None = None) -> tuple[Any, dict[str, dict]]:
    """Train a DDPG run on the planar reacher up to its diagnostic step, diagnose its actor and critic
    (:func:`reacher.algorithms.diagnostics.policy_diagnostics`), go on to its last step from
    there and diagnose again. The early stage keeps a checkpoint of its own until the run is
    written, so that a resumed run diagnoses the same early networks."""
    from reacher.algorithms.diagnostics import policy_diagnostics
    from reacher.checkpoints import load_checkpoint, save_checkpoint
    from reacher.training import train

    config = spec.config
    kwargs = {"seed": spec.seed, "device": config["device"], "progress": False, **config["hyperparameters"]}
    checkpoint, early_checkpoint = spec.checkpoints(profile)
    if config["env_id"] != PLANAR:  # the diagnostics need the planar arm's kinematics
        return train(config["method"], config["env_id"], steps=config["steps"], checkpoint=checkpoint,
                     env_kwargs=env_kwargs, **kwargs), {}
    early_steps = min(config["diagnostic_steps"], config["steps"])
    early = train(config["method"], config["env_id"], steps=early_steps, checkpoint=early_checkpoint, **kwargs)
    diagnostics = {"early": {"step": early_steps, **policy_diagnostics(early.actor, early.critic)}}
    if not checkpoint.exists():
        save_checkpoint(checkpoint, load_checkpoint(early_checkpoint))
    result = train(config["method"], config["env_id"], steps=config["steps"], checkpoint=checkpoint, **kwargs)
    diagnostics["final"] = {"step": config["steps"], **policy_diagnostics(result.actor, result.critic)}
    return result, diagnostics


def _compute_and_save(spec: RunSpec, profile: str) -> str:
    """Pool task: compute the run, write its record atomically, drop its checkpoint."""
    record = execute_run(spec, profile)
    path = spec.path(profile)
    write_atomic(path, json.dumps(record, indent=1) + "\n")
    for checkpoint in spec.checkpoints(profile):
        checkpoint.unlink(missing_ok=True)
    return str(path)


class ExperimentError(RuntimeError):
    """Some runs failed; every other run's record was written."""


def _interruptible() -> None:
    """Pool initialiser: SIGINT raises KeyboardInterrupt in a run even where the sweep was started
    with SIGINT ignored (a background job), so that :func:`_stop` lets trainings checkpoint."""
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _stop(pool: futures.ProcessPoolExecutor, grace: float = 10.0) -> None:
    """Stop the pool's runs now: SIGINT first, so that trainings save a last checkpoint and the
    parallel variants stop their workers, then SIGKILL what is left after ``grace`` seconds."""
    processes = list((pool._processes or {}).values())  # noqa: SLF001 (no public way to reach them)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            os.kill(process.pid, signal.SIGINT)
    deadline = time.monotonic() + grace
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join()


BACKENDS = ("pool", "ray")


def run_experiments(names: list[str | Experiment] | str, profile: str | Profile = "quick", processes: int | None = None,
                    force: bool = False, device: str = "cpu", progress: bool = True, backend: str = "pool",
                    address: str | None = None, core_hours: float | None = None) -> dict[str, list[dict]]:
    """Compute the missing runs of the experiments ``names`` and return every run's record.

    :param processes: size of the process pool (default: one per core); with ``backend="ray"`` and
        no ``address``, the CPUs of the local Ray instance started for the sweep
    :param force: rerun finished runs too (their records are replaced when the new ones finish)
    :param backend: ``"pool"`` (spawned processes on this machine) or ``"ray"`` (Ray tasks, on a
        local instance or on the cluster at ``address``; see :func:`_run_on_ray`)
    :param address: a Ray cluster's address (``"HOST:PORT"`` or ``"auto"``), for ``backend="ray"``
    :param core_hours: compute missing runs only as long as their estimated cost
        (:func:`protocol_cost`, from the quick records) adds up to at most this; the others are
        listed with their cost and not computed. None: the profile's ``unasked_core_hours``
        (unlimited at smoke and quick, 0.1 at full); unlimited with ``force``.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r}; expected one of {BACKENDS}")
    if address is not None and backend != "ray":
        raise ValueError(f"address={address!r} is for backend='ray', not {backend!r}")
    profile = get_profile(profile) if isinstance(profile, str) else profile
    experiments = [experiment(name) for name in ([names] if isinstance(names, (str, Experiment)) else names)]
    if processes is None:
        processes = os.cpu_count() or 1
    if not (isinstance(processes, int) and processes > 0):
        raise ValueError(f"processes={processes!r}; expected a positive int (or None: one per core)")
    requested = [spec for declared in experiments for spec in run_specs(declared, profile, device)]
    specs = list({str(spec): spec for spec in [r for spec in requested for r in spec.requires] + requested}.values())
    pending = [spec for spec in specs if force or not spec.path(profile.name).exists()]
    limit = math.inf if force else profile.unasked_core_hours if core_hours is None else core_hours
    if pending and math.isfinite(limit):
        pending = _affordable(pending, profile, limit)
    if force:
        for spec in pending:
            for checkpoint in spec.checkpoints(profile.name):
                checkpoint.unlink(missing_ok=True)
    failures: list[str] = []
    bar = tqdm(total=len(specs), initial=len(specs) - len(pending), desc=f"runs ({profile.name})", unit="run",
               disable=not progress)
    if backend == "ray":
        try:
            if pending:  # a finished sweep is read back without starting Ray
                _run_on_ray(pending, profile.name, processes if address is None else None, address, bar, failures)
        finally:
            bar.close()
        if failures:
            raise ExperimentError(f"{len(failures)} of {len(specs)} runs failed:\n" + "\n".join(failures))
        return {declared.name: load_records(declared, profile, device) for declared in experiments}
    running: dict[futures.Future, RunSpec] = {}

    def new_pool() -> futures.ProcessPoolExecutor:
        return futures.ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("spawn"),
                                           initializer=_interruptible)

    pool, broken = new_pool(), False
    try:
        while pending or running:
            busy = sum(min(s.cores, processes) for s in running.values())
            waiting_for = {str(s) for s in [*pending, *running.values()]}
            # start every pending run that fits into the free cores (a big one waits for an empty pool)
            # and whose required runs are written
            for spec in list(pending) if not broken else []:
                need = min(spec.cores, processes)
                readiness = _readiness(spec, waiting_for, profile.name)
                if readiness == "wait":
                    continue
                if readiness != "ready":
                    pending.remove(spec)
                    failures.append(readiness)
                    bar.update(1)
                    continue
                if busy + need <= processes:
                    running[pool.submit(_compute_and_save, spec, profile.name)] = spec
                    pending.remove(spec)
                    busy += need
            done, _ = futures.wait(running, return_when=futures.FIRST_COMPLETED) if running else (set(), set())
            for future in done:
                spec = running.pop(future)
                try:
                    future.result()
                except futures.process.BrokenProcessPool:
                    broken = True
                    failures.append(f"{spec}: its process died (its checkpoint, if any, is kept)")
                except Exception as error:  # one failed run must not lose the others
                    failures.append(f"{spec}: {type(error).__name__}: {error}")
                bar.update(1)
            if broken and not running:  # a killed process breaks the whole pool: start a new one
                pool.shutdown(wait=False)
                pool, broken = new_pool(), False
    except BaseException:  # Ctrl-C (a Jupyter interrupt reaches this process only) or an error here
        _stop(pool)
        raise
    finally:
        bar.close()
    pool.shutdown()
    if failures:
        raise ExperimentError(f"{len(failures)} of {len(specs)} runs failed:\n" + "\n".join(failures))
    return {declared.name: load_records(declared, profile, device) for declared in experiments}


def _affordable(pending: list[RunSpec], profile: Profile, limit: float) -> list[RunSpec]:
    """The runs of ``pending`` of the experiments whose missing runs' estimated core-hours, added
    up experiment by experiment, stay within ``limit`` (an experiment is computed whole or not at
    all; one without an estimate, or that needs a run left out, is left out); the others are
    printed with their cost and how to start them."""
    names = list(dict.fromkeys(spec.experiment.name for spec in pending))
    cost = protocol_cost("quick", profile, names).set_index("experiment")
    per_run = (cost["core-hours"] / cost["runs"]).to_dict()
    chosen: list[RunSpec] = []
    left: list[RunSpec] = []
    total = 0.0
    for name in names:
        runs = [spec for spec in pending if spec.experiment.name == name]
        estimate = len(runs) * per_run.get(name, math.nan)
        if math.isnan(estimate) or total + estimate > limit or any(r in left for s in runs for r in s.requires):
            left += runs
        else:
            chosen += runs
            total += estimate
    if left:
        lines = []
        for name in dict.fromkeys(spec.experiment.name for spec in left):
            n, hours = sum(s.experiment.name == name for s in left), per_run.get(name, math.nan)
            lines.append(f"  {name}: {n} run{'s' * (n > 1)}, " + (f"≈ {n * hours:.1f} core-hours" if not math.isnan(hours)
                                                                   else "cost not measured"))
        print(f"not computed at profile {profile.name!r} (a notebook starts at most {limit:g} estimated core-hours "
              f"by itself):\n" + "\n".join(lines) + f"\nstart them by name: python -m reacher.experiments run "
              f"{' '.join(dict.fromkeys(s.experiment.name for s in left))} --profile {profile.name}", flush=True)
    return chosen


def _readiness(spec: RunSpec, waiting_for: set[str], profile: str) -> str:
    """Whether ``spec`` can start, for either backend: ``"wait"`` while a run it requires is among
    ``waiting_for`` (pending or running), ``"ready"`` when every one is written, else the failure
    to report (a required run ended without its record)."""
    if any(str(r) in waiting_for for r in spec.requires):
        return "wait"
    if any(not r.path(profile).exists() for r in spec.requires):
        return f"{spec}: its required run {', '.join(map(str, spec.requires))} failed"
    return "ready"


def _files_of(spec: RunSpec, profile: str) -> list[Path]:
    """What a finished run leaves in the results folder: a pretraining's model, then its record."""
    return ([spec.model_path(profile)] if spec.experiment.method == "pretrain" else []) + [spec.path(profile)]


def _ray_task(spec: RunSpec, profile: str, inputs: dict[str, bytes]) -> dict[str, bytes]:
    """A Ray task: put the files of the runs it requires into this machine's results folder,
    compute the run, and return the files it made (relative path → bytes) for the driver to write."""
    root = paths.results_dir(profile)
    for relative, data in inputs.items():
        if not (root / relative).exists():
            write_atomic(root / relative, data)
    record = execute_run(spec, profile)
    write_atomic(spec.path(profile), json.dumps(record, indent=1) + "\n")
    outputs = {str(path.relative_to(root)): path.read_bytes() for path in _files_of(spec, profile)}
    for checkpoint in spec.checkpoints(profile):
        checkpoint.unlink(missing_ok=True)
    return outputs


def _run_on_ray(pending: list[RunSpec], profile: str, cpus: int | None, address: str | None, bar: Any,
                failures: list[str], grace: float = 10.0) -> None:
    """The Ray backend: each pending run a Ray task asking for its cores (a parallel variant's
    workers, at most a node's CPUs) and a GPU where its device is CUDA; a run starts when the runs
    it requires are written. The tasks return their files and the driver writes them atomically
    into its own results folder, so records land where the sweep was started, whichever machine
    computed them. A task's checkpoints stay on the machine that ran it: a sweep interrupted and
    started again resumes a run from its checkpoint where Ray places it on the same machine (or
    where the machines share the results folder), and starts it anew otherwise. Ctrl-C cancels the
    tasks (a training saves its checkpoint) and waits ``grace`` seconds for them."""
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        env = {"REACHER_OUTPUT": os.environ["REACHER_OUTPUT"]} if "REACHER_OUTPUT" in os.environ else {}
        ray.init(address=address, num_cpus=cpus, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": env} if env else None, logging_level="ERROR")
    root = paths.results_dir(profile)
    largest = max(node["Resources"].get("CPU", 1) for node in ray.nodes() if node["Alive"])
    task = ray.remote(max_retries=0)(_ray_task)
    running: dict[Any, RunSpec] = {}
    try:
        while pending or running:
            waiting_for = {str(s) for s in [*pending, *running.values()]}
            for spec in list(pending):
                readiness = _readiness(spec, waiting_for, profile)
                if readiness == "wait":
                    continue
                pending.remove(spec)
                if readiness != "ready":
                    failures.append(readiness)
                    bar.update(1)
                    continue
                inputs = {str(path.relative_to(root)): path.read_bytes() for r in spec.requires for path in _files_of(r, profile)}
                gpus = 1 if str(spec.config.get("device", "cpu")).startswith("cuda") else 0
                running[task.options(num_cpus=min(spec.cores, largest), num_gpus=gpus).remote(spec, profile, inputs)] = spec
            if not running:
                continue
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                spec = running.pop(ref)
                try:
                    outputs = ray.get(ref)
                except ray.exceptions.RayTaskError as error:  # the run raised: report it, keep the others
                    cause = error.cause if error.cause is not None else error
                    failures.append(f"{spec}: {type(cause).__name__}: {cause}")
                except ray.exceptions.RayError as error:  # its worker or node died
                    failures.append(f"{spec}: its Ray task died ({type(error).__name__}); its checkpoint, if any, is kept")
                else:
                    for relative, data in outputs.items():  # the record last: it marks the run finished
                        write_atomic(root / relative, data)
                bar.update(1)
    except BaseException:
        for ref in running:
            ray.cancel(ref)  # a KeyboardInterrupt inside the task: its training checkpoints
        ray.wait(list(running), num_returns=len(running), timeout=grace)
        raise
    finally:
        if started_here:
            ray.shutdown()


def load_records(name: str | Experiment, profile: str | Profile = "quick", device: str = "cpu") -> list[dict]:
    """The finished runs of experiment ``name`` under ``profile`` (only those of its current
    protocol), in run order."""
    profile = get_profile(profile) if isinstance(profile, str) else profile
    records = []
    for spec in run_specs(name, profile, device):
        path = spec.path(profile.name)
        if path.exists():
            records.append(json.loads(path.read_text()))
    return records


def scores_table(records: dict[str, list[dict]]) -> pd.DataFrame:
    """One row per test of every run: experiment, label, run, seed, test, test_seed, episodes,
    success_rate, mean_steps, mean_return."""
    rows = [{"experiment": name, "label": record["label"], "run": record["run"], "seed": record["seed"], **test}
            for name, runs in records.items() for record in runs for test in record["tests"]]
    return pd.DataFrame(rows, columns=["experiment", "label", "run", "seed", "test", "test_seed", "episodes", "success_rate",
                                       "mean_steps", "mean_return"])


SECTION_NOTEBOOKS: dict[str, str] = {"5.3": "03", "5.3, external check": "03", "6.1": "04", "6.1, ablation": "04",
                                     "6.1, schedules": "04",
                                     "6.2, pretraining": "05", "6.2": "05", "6.3, pretraining": "06", "6.3": "06"}
"""The notebook that shows each thesis section's experiments."""


def protocol_cost(measured: str | Profile = "quick", target: str | Profile = "full",
                  names: list[str] | None = None) -> pd.DataFrame:
    """What ``target``'s runs would cost in core-hours, from the wall times that ``measured``'s
    records hold: core-seconds per environment step (DDPG variants), per batch (pretrainings, inverse models) or
    per run (the rest), times ``target``'s steps or batches; what a run spends besides (its tests,
    a memory's generation) scales with its test episodes. A parallel variant is charged every
    core of the machine it ran on (its workers filled them) in the process schedule, one in the
    lockstep schedule; any other run one core. Notebook
    03's single runs are charged at the rate of the same variant's 6.1 runs (the same code on the
    same arm), and a lockstep run of ``target`` at the rate of the same variant's lockstep runs
    on the planar reacher where ``measured`` has only worker processes of it (on pixels, at the
    process schedule's rate: an upper bound). An experiment with no such record has no estimate
    (NaN)."""
    measured = get_profile(measured) if isinstance(measured, str) else measured
    target = get_profile(target) if isinstance(target, str) else target
    rows = []
    for name, declared in EXPERIMENTS.items():
        if names is not None and name not in names:
            continue
        source = name.replace("training_", "physical_", 1) if declared.budget == "training" else name
        specs, note = run_specs(name, target), ""
        if specs[0].lockstep and not run_specs(source, measured)[0].lockstep:
            # a lockstep run costs what the same variant's lockstep runs on the same arm cost
            lockstep_source = f"physical_{declared.method}_lockstep"
            if declared.env_id == PLANAR and lockstep_source in EXPERIMENTS:
                source = lockstep_source
            else:
                note = ", process schedule: an upper bound for lockstep"
        records = load_records(source, measured)
        steps = declared.method in (*LEARNERS, "sb3_comparison")
        unit = {"pretrain": "batch", "inverse_model": "batch"}.get(declared.method, "step" if steps else "run")
        field = {"step": "steps", "batch": "batches"}.get(unit)
        config = specs[0].config
        target_units = config[field] if field else 1
        target_episodes = config.get("tests", 0) * config.get("test_episodes", 0)
        per_unit = other = np.nan
        if records:
            # worker processes filled every core of their machine; a lockstep run took one
            cores = np.array([r["machine"]["cpu_count"] if r["config"].get("workers") and
                              r["config"]["hyperparameters"].get("schedule") != "lockstep" else 1 for r in records])
            wall = np.array([r["wall_time"] for r in records])
            # a resumed run's training time adds up over its attempts, its wall time is the last one's
            training = np.minimum(wall, [r.get("training_wall_time") or (r["wall_time"] if field else 0.0)
                                         for r in records])
            units = np.array([r["config"][field] if field else 1 for r in records])
            episodes = np.array([sum(t["episodes"] for t in r["tests"]) for r in records])
            per_unit = float(np.mean(cores * training / units))
            scale = target_episodes / episodes if episodes.all() else np.ones(len(records))
            other = float(np.mean(cores * (wall - training) * scale))
        rows.append({"notebook": SECTION_NOTEBOOKS.get(declared.thesis_section, "04"), "experiment": name,
                     "measured on": f"{source} ({len(records)} runs{note})" if records else "not measured",
                     "runs": len(specs), "unit": unit, "units per run": target_units,
                     "core-s per unit": per_unit, "core-s per run besides": other,
                     "core-hours": len(specs) * (per_unit * target_units + other) / 3600})
    return pd.DataFrame(rows)


def learning_records(records: list[dict]) -> list[pd.DataFrame]:
    """The learning record of each run (one row per training episode)."""
    return [pd.DataFrame(record["learning"]) for record in records if record.get("learning")]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m reacher.experiments", description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="compute the missing runs of experiments")
    run.add_argument("names", nargs="+", choices=sorted(EXPERIMENTS), metavar="EXPERIMENT")
    run.add_argument("--profile", default="quick")
    run.add_argument("--processes", type=int, default=None)
    run.add_argument("--force", action="store_true")
    run.add_argument("--device", default="cpu")
    run.add_argument("--backend", default="pool", choices=BACKENDS, help="a process pool here, or Ray tasks")
    run.add_argument("--address", default=None, help="the Ray cluster (HOST:PORT or auto) for --backend ray")
    run.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="replace one number of the profile, e.g. --set physical_runs=5")
    listing = commands.add_parser("list", help="list the declared experiments, with their runs found and expected")
    listing.add_argument("--profile", default="quick")
    listing.add_argument("--device", default="cpu")
    args = parser.parse_args(argv)
    if args.command == "list":
        try:
            profile = get_profile(args.profile)
        except ValueError as error:
            sys.exit(f"error: {error}")
        for name, declared in EXPERIMENTS.items():
            specs = run_specs(declared, profile, args.device)
            found = sum(spec.path(profile.name).exists() for spec in specs)
            print(f"{name:40s} {declared.label} ({declared.method}, {declared.env_id}, thesis "
                  f"{declared.thesis_section}) {found}/{len(specs)}")
        return
    try:
        overrides = {}
        for item in args.set:
            name, equals, value = item.partition("=")
            if not equals:
                raise ValueError(f"--set {item!r}; expected NAME=VALUE")
            overrides[name] = json.loads(value)
        profile = get_profile(args.profile, **overrides)
        run_experiments(args.names, profile, args.processes, args.force, args.device, backend=args.backend,
                        address=args.address, core_hours=math.inf)  # named: asked for
    except KeyboardInterrupt:
        sys.exit("interrupted: finished runs are kept, runs in progress resume from their checkpoints")
    except (ValueError, ExperimentError) as error:
        sys.exit(f"error: {error}")


if __name__ == "__main__":
    main()
