"""A run's record, written and read here only: :class:`RunRecord` and its tests (:class:`TestResult`),
an experiment's records, their scores and learning curves."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from reacher.experiments.catalogue import Experiment
from reacher.experiments.runs import run_specs
from reacher.paths import write_atomic
from reacher.profiles import Profile, as_profile


@dataclass(frozen=True)
class TestResult:
    """One test of a run's policy: its episodes' seeds start at ``test_seed``.

    :param test: the test's index within its run
    :param test_seed: the seed of its first episode (the others follow it)
    :param episodes: how many episodes it played
    :param success_rate: the share of them that reached the target
    :param mean_steps: their mean steps (a failed episode counts its limit)
    :param mean_return: their mean return
    :param episode_steps: each episode's steps, in the order of its seed; None in records made before
        they were kept
    :param episode_successes: each episode's success, in the same order; None as ``episode_steps``
    """

    __test__ = False  # not a pytest test class, whatever its name

    test: int
    test_seed: int
    episodes: int
    success_rate: float
    mean_steps: float
    mean_return: float
    episode_steps: list[int] | None = None
    episode_successes: list[bool] | None = None

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TestResult:
        """The test a record's ``tests`` entry holds (:meth:`to_dict` gives it back); ``ValueError``
        where it is none."""
        try:
            return cls(**data)
        except TypeError as error:
            raise ValueError(f"not a record's test ({error})") from None

    def to_dict(self) -> dict[str, Any]:
        """The test as its record writes it; the episodes' lists only where they are kept."""
        data = {"test": self.test, "test_seed": self.test_seed, "episodes": self.episodes,
                "success_rate": self.success_rate, "mean_steps": self.mean_steps, "mean_return": self.mean_return}
        if self.episode_steps is not None:
            data["episode_steps"] = self.episode_steps
        if self.episode_successes is not None:
            data["episode_successes"] = self.episode_successes
        return data


HEAD = ("experiment", "label", "run", "seed", "key", "profile", "config", "versions", "git_commit", "git_dirty",
        "device", "machine", "started", "wall_time")
"""The fields every record has, in the order it writes them first."""
OPTIONAL = ("diagnostics", "training_wall_time", "learning")
"""The common fields that some methods' records lack."""


@dataclass(frozen=True)
class RunRecord:
    """What one run computed and how it was made: the JSON file under
    ``results/<profile>/<experiment>/`` (:func:`write_record`, :func:`read_record`).

    :param experiment: the experiment's name
    :param label: its row's label in the tables
    :param run: the run's index within its experiment
    :param seed: the run's seed
    :param key: the hash of its configuration, part of its file's name
    :param profile: the profile it was computed at
    :param config: its configuration (method, environment, protocol, hyperparameters)
    :param versions: the versions of the packages that computed it
    :param git_commit: the code's commit (None outside a git checkout)
    :param git_dirty: whether the code had uncommitted changes (None outside a git checkout)
    :param device: the device it was asked for
    :param machine: the machine's cores and platform
    :param started: when it started (seconds since the epoch)
    :param wall_time: its wall time in seconds (the last attempt's, where it was resumed)
    :param tests: its policy's tests (none for a method that tests no policy of ours)
    :param learning: its learning record (one entry per training episode), where its method has one
    :param diagnostics: its actor's and critic's diagnostics, where its method makes them
    :param training_wall_time: its training's wall time in seconds (summed over its attempts)
    :param extra: the method's own fields (``losses``, ``errors``, ``representation``, ...), in order
    :param layout: the order of the top-level fields in its file (:meth:`from_dict` keeps the dict's);
        empty: the head, ``extra``, the optional fields that are not None, ``tests``
    :param path: the file it was read from or written to (None for one only computed)
    """

    experiment: str
    label: str
    run: int
    seed: int
    key: str
    profile: str
    config: dict[str, Any]
    versions: dict[str, str | None]
    git_commit: str | None
    git_dirty: bool | None
    device: str
    machine: dict[str, Any]
    started: float
    wall_time: float
    tests: list[TestResult]
    learning: dict[str, list[Any]] | None = None
    diagnostics: dict[str, Any] | None = None
    training_wall_time: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    layout: tuple[str, ...] = field(default=(), compare=False, repr=False)
    path: Path | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        clashes = sorted(set(self.extra) & {*HEAD, *OPTIONAL, "tests"})
        if clashes:
            raise ValueError(f"extra fields {clashes} are the record's own fields; pass them as such")

    @classmethod
    def from_dict(cls, data: dict[str, Any], path: Path | None = None) -> RunRecord:
        """The record that ``data`` (a record's JSON object) holds; :meth:`to_dict` gives back the
        same keys in the same order. Raises ``ValueError`` naming the fields it lacks."""
        missing = [name for name in (*HEAD, "tests") if name not in data]
        if missing:
            raise ValueError(f"not a run's record: no {', '.join(missing)}")
        common = {*HEAD, *OPTIONAL, "tests"}
        return cls(**{name: data[name] for name in HEAD}, tests=[TestResult.from_dict(t) for t in data["tests"]],
                   **{name: data[name] for name in OPTIONAL if name in data},
                   extra={name: value for name, value in data.items() if name not in common},
                   layout=tuple(data), path=path)

    def to_dict(self) -> dict[str, Any]:
        """The record as its file holds it: its fields in :attr:`layout`'s order (those not in it
        before ``tests``, where it is empty or was made without them)."""
        values = {name: getattr(self, name) for name in HEAD} | self.extra
        values |= {name: getattr(self, name) for name in OPTIONAL
                   if getattr(self, name) is not None or name in self.layout}
        values["tests"] = [test.to_dict() for test in self.tests]
        order = [name for name in self.layout if name in values]
        at = order.index("tests") if "tests" in order else len(order)
        order[at:at] = [name for name in values if name not in order and name != "tests"]
        if "tests" not in order:
            order.append("tests")
        return {name: values[name] for name in order}


def write_record(path: Path, record: RunRecord) -> None:
    """Write ``record`` to ``path`` atomically, as JSON (one space of indent, a trailing newline)."""
    write_atomic(path, json.dumps(record.to_dict(), indent=1) + "\n")


def read_record(path: Path) -> RunRecord:
    """The record at ``path``; ``ValueError`` naming the file where it is not a whole record (a
    copy cut short, an edit), and what to do about it."""
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{path} is not a whole record ({error}); delete it, or run its experiment with --force, "
                         "to compute the run again") from None
    if not isinstance(data, dict) or "tests" not in data:
        raise ValueError(f"{path} is not a run's record (no tests); delete it, or run its experiment with --force")
    try:
        return RunRecord.from_dict(data, path)
    except ValueError as error:
        raise ValueError(f"{path} is {error}; delete it, or run its experiment with --force") from None


def load_records(name: str | Experiment, profile: str | Profile = "quick", device: str = "cpu") -> list[RunRecord]:
    """The finished runs of experiment ``name`` under ``profile`` (only those of its current
    protocol), in run order. Raises ``ValueError`` naming a damaged record (:func:`read_record`)."""
    profile = as_profile(profile)
    return [read_record(spec.path()) for spec in run_specs(name, profile, device) if spec.path().exists()]


def scores_table(records: dict[str, list[RunRecord]]) -> pd.DataFrame:
    """One row per test of every run: experiment, label, run, seed, test, test_seed, episodes,
    success_rate, mean_steps, mean_return."""
    rows = [{"experiment": name, "label": record.label, "run": record.run, "seed": record.seed, **test.to_dict()}
            for name, runs in records.items() for record in runs for test in record.tests]
    return pd.DataFrame(rows, columns=["experiment", "label", "run", "seed", "test", "test_seed", "episodes",
                                       "success_rate", "mean_steps", "mean_return"])


def learning_records(records: list[RunRecord]) -> list[pd.DataFrame]:
    """The learning record of each run (one row per training episode)."""
    return [pd.DataFrame(record.learning) for record in records if record.learning]


def trained_state_model(name: str | Experiment, profile: str | Profile = "quick", run: int = 0,
                        device: str = "cpu") -> Any:
    """The state model (a torch module in eval mode, on the CPU) that run ``run`` of the pretraining
    experiment ``name`` wrote beside its record; ``device``: the one its run was asked for (part of its key)."""
    from reacher.representations import load_state_model

    profile = as_profile(profile)
    return load_state_model(run_specs(name, profile, device)[run].model_path())
