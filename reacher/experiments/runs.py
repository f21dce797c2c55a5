"""One run of an experiment: its seed, protocol and key, the files it writes, and the runs it needs first."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from reacher import paths
from reacher.experiments.catalogue import EXPERIMENTS, Experiment
from reacher.experiments.methods import method_of
from reacher.profiles import Profile


@dataclass(frozen=True)
class RunSpec:
    """One run: an experiment, its index among the experiment's runs, its seed and its protocol."""

    experiment: Experiment
    index: int
    seed: int
    config: dict = field(hash=False)
    profile: str = field(compare=False)
    """The profile whose results folder holds its files (not part of its key: a profile names only
    where a run is kept, its protocol says what the run is)."""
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
        """Cores the run keeps busy, as its method says (:meth:`reacher.experiments.methods.Method.cores`:
        a DDPG variant's as its class says, :meth:`DDPG.cores_for`; one for any other method)."""
        return method_of(self.config["method"]).cores(self.config)

    def path(self) -> Path:
        return paths.results_dir(self.profile) / self.experiment.name / self.filename

    def checkpoint(self, stage: str = "") -> Path:
        """Where the training in progress is kept; ``stage="early"``: the one that stops at the
        diagnostic step."""
        name = self.filename.replace(".json", f"-{stage}.pt" if stage else ".pt")
        return paths.results_dir(self.profile) / self.experiment.name / "checkpoints" / name

    def checkpoints(self) -> list[Path]:
        return [self.checkpoint(), self.checkpoint("early")]

    def curve_progress(self) -> Path:
        """Where a run that keeps a learning curve holds the points tested so far, beside its
        checkpoints: a resumed run's checkpoint is past them, so they cannot be tested again."""
        return self.checkpoint().with_suffix(".curve.json")

    def progress_files(self) -> list[Path]:
        """Everything a run in progress keeps, and removes when its record is written."""
        return [*self.checkpoints(), self.curve_progress()]

    def model_path(self) -> Path:
        """Where a pretraining run keeps its trained model, beside its record."""
        return self.path().with_suffix(".model.pt")

    def __str__(self) -> str:
        return f"{self.experiment.name}/{self.filename}"


def devices_for(method: str, hyperparameters: dict) -> tuple[str, ...]:
    """The device types a run of ``method`` can use, as its method says
    (:meth:`reacher.experiments.methods.Method.devices`)."""
    return method_of(method).devices(hyperparameters)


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
    # a run on a device it cannot use (the reference policies need none; the parallel variants'
    # worker processes update shared CPU memory) is the same run whatever device is asked for
    if device.split(":")[0] not in devices_for(declared.method, protocol.get("hyperparameters", {})):
        device = "cpu"
    config = {"method": declared.method, "env_id": declared.env_id, "device": device, **protocol}
    if declared.teacher:  # run i learns the codes of the teacher's run i
        teachers = run_specs(declared.teacher, profile, device)
        return [RunSpec(declared, i, profile.seed + i,
                        {**config, "teacher": {"experiment": t.experiment.name, "seed": t.seed, "key": t.key}},
                        profile.name, (t,))
                for i, t in zip(range(runs), teachers)]
    if not declared.representation:
        return [RunSpec(declared, i, profile.seed + i, config, profile.name) for i in range(runs)]
    # a run on a state model names its pretraining's key, so that a retrained model is a new run
    models = run_specs(declared.representation, profile, device)
    specs = []
    for i in range(runs):
        model = models[i * len(models) // runs]  # each model serves runs / len(models) runs in turn
        link = {"experiment": model.experiment.name, "seed": model.seed, "key": model.key}
        specs.append(RunSpec(declared, i, profile.seed + i, {**config, "representation": link}, profile.name, (model,)))
    return specs


def readiness(spec: RunSpec, waiting_for: set[str]) -> str:
    """Whether ``spec`` can start, for either backend: ``"wait"`` while a run it requires is among
    ``waiting_for`` (pending or running), ``"ready"`` when every one is written, else the failure
    to report (a required run ended without its record)."""
    if any(str(r) in waiting_for for r in spec.requires):
        return "wait"
    if any(not r.path().exists() for r in spec.requires):
        return f"{spec}: its required run {', '.join(map(str, spec.requires))} failed"
    return "ready"


def files_of(spec: RunSpec) -> list[Path]:
    """What a finished run leaves in the results folder: a pretraining's model, then its record."""
    return ([spec.model_path()] if method_of(spec.experiment.method).writes_model else []) + [spec.path()]
