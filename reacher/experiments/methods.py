"""Every kind of method an experiment can run, one object each: its protocol, the devices and cores
a run of it uses, the unit its cost is counted in, and how one run of it is computed.

:data:`METHODS` maps an :attr:`Experiment.method <reacher.experiments.catalogue.Experiment.method>`
to its object; the catalogue, the run specs, the runner and the cost estimate ask it instead of
branching on the name. A new kind of method is a subclass of :class:`Method` and an entry of
:data:`METHODS`, both here; a new DDPG-family algorithm is an entry of
:data:`reacher.learning.algorithms.ALGORITHMS` only (its :class:`DDPGMethod` is built from it). ::

    method = METHODS["distributed_ddpg"]
    method.unit, method.devices({"schedule": "lockstep"})     # "step", ("cpu", "cuda"); in processes ("cpu",)
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from reacher import paths
from reacher.learning.algorithms import ALGORITHMS
from reacher.learning.algorithms.diagnostics import PROBE_STATES
from reacher.learning.sb3_baseline import SB3_ALGORITHMS, SB3_SETTINGS
from reacher.paths import write_atomic
from reacher.profiles import Profile, StateModelConfig, get_hyperparameters, key_hyperparameters

PLANAR, DART = "reacher/PlanarReacher-v0", "reacher/DartReacher-v0"
ENCODED = "reacher/EncodedPlanarReacher-v0"
PIXELS = "reacher/PixelPlanarReacher-v0"
"""The environments that the methods' protocols and probes tell apart (the catalogue names them too)."""

BUDGETS = {"training": ("training_runs", "training_steps", "training_workers"),
           "physical": ("physical_runs", "physical_steps", "training_workers"),
           "ablation": ("ablation_runs", "ablation_steps", "ablation_workers"),
           "mujoco": ("mujoco_runs", "mujoco_steps", "training_workers"),
           "sb3": ("physical_runs", "sb3_steps", "training_workers"),
           "hybrid": ("hybrid_runs", "hybrid_steps", "training_workers"),
           "ladder": ("ladder_runs", "ladder_steps", "training_workers"),
           "endtoend": ("endtoend_runs", "endtoend_steps", "training_workers"),
           "pixel_learner": ("pixel_learner_runs", "pixel_learner_steps", "training_workers"),
           "pixel_ablation": ("pixel_ablation_runs", "pixel_ablation_steps", "training_workers"),
           "vector_learner": ("vector_learner_runs", "vector_learner_steps", "training_workers"),
           "pixel_vector": ("vector_learner_runs", "pixel_vector_steps", "training_workers")}
"""The profile fields (runs, steps, workers) of each budget a DDPG or SB3 experiment can ask for; a
field of one number a rung (``ladder_steps``) gives the experiment's ``rung``'s."""
PIXEL_BUDGETS = ("pixel_learner", "pixel_ablation")
"""The budgets of the pixel learner beyond the thesis, whose runs keep a learning curve."""

CHECKPOINT_SECONDS = 120.0
"""Seconds between a training's checkpoints: what a killed run loses at most. A pixel run's replay
memory of frames makes its checkpoint tens of MB (0.8 GB before its frames were compressed); written
every 30 s it cost seconds each time."""


def evaluation_seed(run_seed: int, test: int) -> int:
    """Seed of test ``test`` of the run with ``run_seed``: tests never share episodes with each
    other, with other runs, or with the training (whose seeds are small)."""
    return 1_000_000 + 10_000 * run_seed + 1000 * test


@dataclass
class Execution:
    """What one run of a method computed, for :func:`reacher.experiments.execution.execute_run` to
    test and record."""

    extra: dict[str, Any] = field(default_factory=dict)
    """Fields of the record beside the protocol and provenance (a training's wall time, say)."""
    learning: dict[str, list] | None = None
    """The learning record (episodes, returns, steps), column by column; None where nothing learns by episodes."""
    policy: Callable[[Any], Any] | None = None
    """The policy to test: observation → action; None for a method that is not tested (:attr:`Method.tested`)."""


class Method:
    """What every kind of method has. An experiment (a :class:`reacher.experiments.catalogue.Experiment`)
    names one by :attr:`name`; a run (a :class:`reacher.experiments.runs.RunSpec`) is computed by
    :meth:`execute`.

    :param name: its key in :data:`METHODS` and the ``method`` of the experiments that run it
    """

    unit: str = "run"
    """What its cost is counted in (:func:`reacher.experiments.cost.protocol_cost`): ``"step"``,
    ``"batch"`` or ``"run"``."""
    unit_field: str | None = None
    """The protocol's field that counts :attr:`unit` (``"steps"``, ``"batches"``); None: one per run."""
    tested: bool = True
    """Whether the runner tests the policy it returns (:func:`reacher.learning.evaluation.evaluate_policy`)."""
    writes_model: bool = False
    """Whether a run leaves a model file beside its record (:meth:`RunSpec.model_path`)."""

    def __init__(self, name: str) -> None:
        self.name = name

    def protocol(self, experiment: Any, profile: Profile) -> dict[str, Any]:
        """The numbers of one run of ``experiment`` under ``profile`` (all that its result depends on)."""
        raise NotImplementedError

    def devices(self, hyperparameters: dict[str, Any]) -> tuple[str, ...]:
        """The device types a run can use, given its protocol's hyperparameters: the CPU."""
        return ("cpu",)

    def cores(self, config: dict[str, Any]) -> int:
        """The cores a run with ``config`` keeps busy: one."""
        return 1

    def execute(self, spec: Any, env_kwargs: dict[str, Any] | None = None) -> Execution:
        """Compute run ``spec`` (a :class:`reacher.experiments.runs.RunSpec`) on an environment made
        with ``env_kwargs``: its record's extra fields, its learning record and the policy to test."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


class DDPGMethod(Method):
    """A DDPG-family learner of :data:`reacher.learning.algorithms.ALGORITHMS`, whose class says the
    devices and cores of a run; trained in stages and diagnosed (:func:`train_and_diagnose`).

    :param name: the algorithm's key in ``ALGORITHMS``
    """

    unit, unit_field = "step", "steps"

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.algorithm = ALGORITHMS[name]

    def protocol(self, experiment: Any, profile: Profile) -> dict[str, Any]:
        runs, steps, workers = (getattr(profile, field) for field in BUDGETS[experiment.budget])
        if experiment.rung is not None:  # a ladder's field gives one number a rung
            steps = steps[experiment.rung]
        pixels = experiment.budget in ("endtoend", *PIXEL_BUDGETS)
        test_episodes = profile.endtoend_test_episodes if pixels else profile.test_episodes
        protocol = {"runs": runs, "steps": steps, "tests": 1, "test_episodes": test_episodes,
                    "diagnostic_steps": profile.diagnostic_steps}
        if profile.probe_states != PROBE_STATES:  # named only where it differs: the keys of the first records stay
            protocol["probe_states"] = profile.probe_states
        if experiment.budget in PIXEL_BUDGETS:  # a learning curve: tests and diagnostics along the way
            protocol.update(curve_points=profile.curve_points, curve_episodes=profile.test_episodes)
        overrides = dict(experiment.hyperparameters)
        if self.algorithm.parallel:
            protocol["workers"] = overrides["workers"] = workers
            overrides.setdefault("schedule", profile.parallel_schedule)
        # every hyperparameter, so that changed defaults never reuse a stale run (those added
        # since the first records only where they differ from their default: the old keys stay)
        protocol["hyperparameters"] = key_hyperparameters(get_hyperparameters(**overrides))
        return protocol

    def devices(self, hyperparameters: dict[str, Any]) -> tuple[str, ...]:
        return self.algorithm.devices_for(get_hyperparameters(**hyperparameters))

    def cores(self, config: dict[str, Any]) -> int:
        return self.algorithm.cores_for(get_hyperparameters(**config["hyperparameters"]))

    def execute(self, spec: Any, env_kwargs: dict[str, Any] | None = None) -> Execution:
        from reacher.learning.training import ActorPolicy

        result, diagnostics = train_and_diagnose(spec, env_kwargs or {})
        return Execution({"diagnostics": diagnostics, "training_wall_time": result.wall_time},
                         result.record.to_dict(orient="list"), ActorPolicy(result.actor))


class SB3Method(Method):
    """Stable-Baselines3's TD3 or SAC (:data:`reacher.learning.sb3_baseline.SB3_ALGORITHMS`), trained
    by SB3 and tested as ours are, on any device.

    :param name: ``"sb3_td3"`` or ``"sb3_sac"``
    """

    unit, unit_field = "step", "steps"

    def protocol(self, experiment: Any, profile: Profile) -> dict[str, Any]:
        runs, steps, _ = (getattr(profile, field) for field in BUDGETS[experiment.budget])
        return {"runs": runs, "steps": steps, "tests": 1, "test_episodes": profile.test_episodes,
                "max_episode_steps": get_hyperparameters().max_episode_steps if experiment.env_id == PLANAR else None,
                "settings": SB3_SETTINGS[self.name]}

    def devices(self, hyperparameters: dict[str, Any]) -> tuple[str, ...]:
        return ("cpu", "cuda")

    def execute(self, spec: Any, env_kwargs: dict[str, Any] | None = None) -> Execution:
        from reacher.learning.sb3_baseline import train_sb3

        config = spec.config
        model, record, wall_time = train_sb3(self.name, config["env_id"], config["steps"], spec.seed, spec.checkpoint(),
                                             False, config["device"], config["max_episode_steps"])

        def policy(observation):  # its deterministic actions, on the environment's scale
            return model.predict(observation, deterministic=True)[0]

        return Execution({"training_wall_time": wall_time}, record.to_dict(orient="list"), policy)


class PretrainMethod(Method):
    """A state model's pretraining (thesis 6.2, 6.3) on a memory of random-action episodes: its model
    is written beside the record, with its held-out errors and losses; no policy to test."""

    unit, unit_field = "batch", "batches"
    tested, writes_model = False, True

    def protocol(self, experiment: Any, profile: Profile) -> dict[str, Any]:
        model = dict(experiment.state_model)
        env = model.pop("env", "planar")
        memory = {"episodes": profile.memory_episodes, "heldout_episodes": profile.memory_heldout_episodes,
                  "steps": 1000, "seed": profile.seed, "background_noise": model["background_noise"]}
        if env != "planar":  # named only where it is not the planar reacher: 6.2's keys stay as they were
            memory.update(env=env, episodes=profile.dart_memory_episodes)
        batches = profile.pretrain_batches if experiment.rung is None else profile.ladder_batches[experiment.rung]
        return {"runs": profile.pretrain_runs, **model, "batches": batches, "memory": memory,
                "model_config": dataclasses.asdict(StateModelConfig())}

    def devices(self, hyperparameters: dict[str, Any]) -> tuple[str, ...]:
        return ("cpu", "cuda")

    def execute(self, spec: Any, env_kwargs: dict[str, Any] | None = None) -> Execution:
        """The memory (built once, shared by every model of its background), the model trained and
        written beside the record, its held-out errors and loss curve."""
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
        return Execution({"model": spec.model_path().name, "training_wall_time": result.wall_time,
                          "batches_per_second": result.batches_per_second, "memory": memory.spec.name,
                          "errors": heldout_errors(result.model, memory),
                          "losses": result.losses.to_dict(orient="list")})


class InverseModelMethod(Method):
    """The inverse model of thesis 6.1 (angles and the next gripper position → the action), trained
    on random transitions and tested reaching for the true target; on the Dart reacher one model."""

    unit, unit_field = "batch", "batches"

    def protocol(self, experiment: Any, profile: Profile) -> dict[str, Any]:
        dart = experiment.env_id == DART
        return {"runs": 1 if dart else profile.inverse_runs, "data_episodes": profile.inverse_episodes,
                "batches": profile.inverse_batches, "batch_size": profile.inverse_batch_size,
                "tests": profile.dart_inverse_tests if dart else profile.inverse_tests,
                "test_episodes": profile.dart_test_episodes if dart else profile.test_episodes}

    def devices(self, hyperparameters: dict[str, Any]) -> tuple[str, ...]:
        return ("cpu", "cuda")

    def execute(self, spec: Any, env_kwargs: dict[str, Any] | None = None) -> Execution:
        from reacher.learning.inverse_model import InverseModelPolicy, collect_random_transitions, train_inverse_model

        config, seed = spec.config, spec.seed
        data = collect_random_transitions(config["env_id"], config["data_episodes"], seed=seed)
        trained = time.time()
        model = train_inverse_model(data, config["batches"], config["batch_size"], seed=seed,
                                    device=config["device"], progress=False)
        return Execution({"transitions": len(data), "training_wall_time": time.time() - trained},
                         policy=InverseModelPolicy(model))


class SB3ComparisonMethod(Method):
    """Our DDPG and SB3's trained side by side on Pendulum-v1
    (:func:`reacher.learning.sb3_baseline.compare_on_pendulum`): both learning curves and both
    test returns, recorded as they are (no policy test of ours)."""

    unit, unit_field = "step", "steps"
    tested = False

    def protocol(self, experiment: Any, profile: Profile) -> dict[str, Any]:
        from reacher.learning.sb3_baseline import PENDULUM_HYPERPARAMETERS, PENDULUM_TEST_EPISODES

        return {"runs": 1, "steps": profile.pendulum_steps, "test_episodes": PENDULUM_TEST_EPISODES,
                "hyperparameters": PENDULUM_HYPERPARAMETERS}

    def execute(self, spec: Any, env_kwargs: dict[str, Any] | None = None) -> Execution:
        from reacher.learning.sb3_baseline import compare_on_pendulum

        curves, tests = compare_on_pendulum(spec.config["steps"], seed=spec.seed,
                                            test_episodes=spec.config["test_episodes"])
        return Execution({"curves": curves.to_dict(orient="list"), "comparison": tests.to_dict(orient="list")})


class ReferencePolicyMethod(Method):
    """A reference policy of every success table (docs/design.md §5): nothing trained, tested as
    the inverse model is (its tests of the profile's test episodes)."""

    def protocol(self, experiment: Any, profile: Profile) -> dict[str, Any]:
        return {"runs": 1, "tests": profile.inverse_tests, "test_episodes": profile.test_episodes}


class RandomPolicyMethod(ReferencePolicyMethod):
    """Uniformly random actions (:class:`reacher.learning.policies.RandomPolicy`), seeded by the run."""

    def execute(self, spec: Any, env_kwargs: dict[str, Any] | None = None) -> Execution:
        from reacher.learning.policies import RandomPolicy

        return Execution(policy=RandomPolicy(spec.seed))


class ConstantActionMethod(ReferencePolicyMethod):
    """The best constant action of a grid search (:func:`reacher.learning.evaluation.best_constant_action`)."""

    def protocol(self, experiment: Any, profile: Profile) -> dict[str, Any]:
        protocol = super().protocol(experiment, profile)
        protocol.update(grid=profile.constant_action_grid, grid_episodes=profile.constant_action_episodes)
        return protocol

    def execute(self, spec: Any, env_kwargs: dict[str, Any] | None = None) -> Execution:
        from reacher.learning.evaluation import best_constant_action
        from reacher.learning.policies import ConstantPolicy

        action, _ = best_constant_action(spec.config["grid"], spec.config["grid_episodes"], seed=spec.seed)
        return Execution({"action": action.tolist()}, policy=ConstantPolicy(action))


class JacobianMethod(ReferencePolicyMethod):
    """The analytic Jacobian controller (:class:`reacher.learning.policies.JacobianPolicy`)."""

    def execute(self, spec: Any, env_kwargs: dict[str, Any] | None = None) -> Execution:
        from reacher.learning.policies import JacobianPolicy

        return Execution(policy=JacobianPolicy())


METHODS: dict[str, Method] = {method.name: method for method in [
    *(DDPGMethod(name) for name in ALGORITHMS),
    *(SB3Method(name) for name in SB3_ALGORITHMS),
    PretrainMethod("pretrain"),
    InverseModelMethod("inverse_model"),
    SB3ComparisonMethod("sb3_comparison"),
    RandomPolicyMethod("random"),
    ConstantActionMethod("constant"),
    JacobianMethod("jacobian"),
]}
"""Every kind of method by the name an experiment gives it. A method of one's own (a test's) is an
entry added here: everything that dispatches on a method reads this dict when it runs."""


def method_of(name: str) -> Method:
    """The method ``name`` of :data:`METHODS`, or a clear error."""
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; expected one of {list(METHODS)}")
    return METHODS[name]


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


def train_and_diagnose(spec: Any, env_kwargs: dict | None = None) -> tuple[Any, dict[str, Any]]:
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
    # a checkpoint already past a point (its curve file lost, or carried from another machine) no longer
    # holds that point's actor: the point is left out, not filled with a later actor's test
    resumed_at = (load_checkpoint(checkpoint) or {}).get("step", 0) if points else 0
    for step in [config["steps"] * (i + 1) // points for i in range(points - 1)] if points else []:
        if step <= early_steps or step in {point["step"] for point in curve} or step < resumed_at:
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
