"""The ``smoke``, ``quick`` and ``full`` profiles: every protocol number, one place for all of them.

``full`` is the thesis' protocol, ``quick`` the largest run that a 2-core laptop finishes in hours
while the effect still shows, ``smoke`` checks that everything runs in seconds. A notebook asks for
a profile by name and may override any single number of it::

    cfg = get_profile("quick", reference_episodes=100)
"""


from __future__ import annotations

import json
import math
import shlex
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from reacher.profiles.hyperparameters import CHOICES, checked_replace


@dataclass(frozen=True)
class Profile:
    """Every number of one protocol. Field docs say where the number comes from."""

    name: str
    seed: int
    """Base seed; run ``i`` of an experiment uses ``seed + i``."""

    unasked_core_hours: float
    """Missing runs that :func:`reacher.experiments.run_experiments` computes unasked (a notebook
    that reads its experiments): at most this many estimated core-hours; the rest are listed with
    their cost and left alone until asked for by name (``python -m reacher.experiments run``) or
    with ``rerun``. Unlimited at ``smoke`` and ``quick``; at ``full`` a notebook never starts a
    sweep of hundreds of core-hours by accident."""

    # Notebook 01 (thesis 5.1): reference policies and throughput.
    reference_episodes: int
    """Episodes per reference policy (random, best constant action, Jacobian controller)."""
    constant_action_grid: int
    """Grid points per action dimension in the search for the best constant action."""
    constant_action_episodes: int
    """Episodes per grid point in that search (the winner is then re-evaluated on fresh seeds)."""
    throughput_seconds: float
    """Wall time each throughput measurement runs for."""
    throughput_batch: int
    """Number of arms in the batched environment when its throughput is measured."""
    renderer_agreement_states: int
    """Random states on which the matplotlib and the fast renderer are compared."""
    dart_reference_episodes: int
    """Episodes per reference policy on the Dart reacher (one DART world, so slower)."""

    # Notebook 02 (thesis 5.2): parallel and remote simulation.
    parallel_max_workers: int
    """Largest N of AsyncEnvironments and server clients measured (N = 1, 2, 4, ... up to it)."""
    parallel_seconds: float
    """Wall time of each parallel throughput measurement."""
    fork_parent_mib: int
    """Size of the tensor the parent holds when fork and spawn children are compared."""

    # Notebook 03 (thesis 5.3): the three DDPG variants.
    training_runs: int
    """Runs of each variant for notebook 03's learning curves (a glimpse; notebook 04 compares)."""
    training_steps: int
    """Environment steps of each variant's run for its learning curve (all workers together)."""
    training_workers: int
    """Workers of the distributed and the asynchronous variant."""
    parallel_schedule: str
    """The schedule (``Hyperparameters.schedule``) of every run of the parallel variants that does
    not name one: ``"processes"`` at ``quick``, where the committed records were made so;
    ``"lockstep"`` at ``full`` (the thesis' budget is affordable on a few cores only so) and at
    ``smoke`` (a smoke run waits longer for its spawned workers, each importing torch for about 4 s,
    than it trains, and the test suite makes dozens of them)."""
    speed_steps: int
    """Timed steps of the training throughput measurement (per worker for the parallel ones)."""
    schedule_speed_steps: int
    """Steps of each whole run that times the parallel variants' two schedules on physical states."""
    schedule_speed_pixel_steps: int
    """The same on pixels."""
    pendulum_steps: int
    """Steps of our DDPG and SB3's on Pendulum-v1 (the external check)."""
    test_episodes: int
    """Test episodes of a trained actor (the thesis: 100)."""

    # Notebook 04 (thesis 6.1): physical states for training and testing.
    physical_runs: int
    """Runs (seeds) of each DDPG variant (the thesis: 15)."""
    physical_steps: int
    """Environment steps of each run, all workers together (the thesis: 1 600 000)."""
    inverse_episodes: int
    """Random-action episodes (up to 1000 steps each) that the inverse model learns from (the thesis: 1000)."""
    inverse_batches: int
    """Minibatches of one inverse model's training (the thesis: 250 000)."""
    inverse_batch_size: int
    """Transitions per minibatch (the thesis: 1000)."""
    inverse_runs: int
    """Inverse models trained from scratch on the planar reacher (the thesis: 3)."""
    inverse_tests: int
    """Tests of ``test_episodes`` episodes per planar inverse model, and per reference policy (the thesis: 5)."""
    dart_inverse_tests: int
    """Tests of the one inverse model on the Dart reacher (the thesis: 3)."""
    dart_test_episodes: int
    """Episodes of each of those tests (the thesis: 500)."""
    walltime_steps: int
    """Steps of the short trainings that time the asynchronous variant by number of workers."""
    diagnostic_steps: int
    """Step at which every DDPG run's actor and critic are diagnosed early in training (corner
    saturation, the critic's ∂Q/∂a against the reward's), besides at its end."""
    probe_states: int
    """Probe states those diagnostics use, drawn like episode starts (rendered or encoded where the
    run observes frames): 2 000 at ``quick`` and ``full``; 200 at ``smoke``, where the 2 000 frames'
    passes through actor and critic took 11 of a 48-s smoke pixel run's seconds."""

    sb3_steps: int
    """Environment steps of each beyond-the-thesis TD3 and SAC run (Stable-Baselines3) on the planar
    reacher, ``physical_runs`` of them: 6.1's ``physical_steps`` at ``quick`` and ``full``, the same
    budget as the thesis' algorithms; fewer at ``smoke``, where each step's update of a 256 batch
    on 400-300 networks (62 ms for SAC on one core, SB3's default batch against our DDPG's 32) made
    these runs the longest of notebook 04's smoke execution."""

    mujoco_runs: int
    """Runs of the DDPG baseline on Gymnasium's MuJoCo ``Reacher-v5`` (the external check, not in the thesis)."""
    mujoco_steps: int
    """Environment steps of each of those runs (published figures: 1 000 000)."""

    # Notebook 04, the ablation of the parallel variants' corner policies (not in the thesis).
    ablation_runs: int
    """Runs (seeds) of each cell of the ablation."""
    ablation_steps: int
    """Environment steps of each ablation run, all workers together."""
    ablation_workers: int
    """Workers of the parallel variants in the ablation."""

    # Notebook 05 (thesis 6.2): state models pretrained on random-action frames, DDPG on their output.
    memory_episodes: int
    """Random-action episodes of 1000 steps that the state models learn from (the thesis: 1000)."""
    memory_heldout_episodes: int
    """Episodes more, held out, on which the models' errors are measured (the thesis: none)."""
    pretrain_runs: int
    """Pretrainings of each state model (the thesis: 2)."""
    pretrain_batches: int
    """Minibatches of 250 of each pretraining (the thesis: 100 000)."""
    hybrid_runs: int
    """DDPG runs on each pretrained model's output (the thesis: 3)."""
    hybrid_steps: int
    """Environment steps of each of those runs (the thesis does not say; full: 6.1's 1 600 000)."""
    ladder_batches: tuple[int, ...]
    """Beyond the thesis, the budget ladder of 6.2's best thesis row (the autoencoder with physical
    states, no background): each rung's pretraining batches, one of :data:`LADDER_RUNGS` (the
    thesis' own 100 000 are priced, not run)."""
    ladder_steps: tuple[int, ...]
    """Each rung's environment steps of the DDPG baseline on that rung's model (the thesis' 1 600 000
    priced, not run)."""
    ladder_runs: int
    """DDPG runs on each rung's model."""

    # Notebook 06 (thesis 6.3): pixel-only models pretrained on the same planar memory (its clean
    # version) with 6.2's runs, batches and DDPG budget, and one Dart memory.
    dart_memory_episodes: int
    """Random-action episodes of 1000 steps of the Dart reacher's colour frames (the thesis does not say)."""
    endtoend_runs: int
    """Runs of each variant learning end to end from pixels (the thesis: 1, of the asynchronous one)."""
    endtoend_steps: int
    """Environment steps of each (the thesis does not say; full: 6.1's 1 600 000)."""
    endtoend_test_episodes: int
    """Test episodes of each end-to-end actor (the thesis: 500)."""

    # Notebook 06, beyond the thesis: the pixel learner that reaches, and its ablation.
    pixel_learner_runs: int
    """Runs (seeds) of the shared-encoder DDPG from pixels."""
    pixel_learner_steps: int
    """Environment steps of each: 500 000, what DrQ-v2 needs on DeepMind Control's reacher_easy."""
    pixel_ablation_runs: int
    """Runs of each cell of its ablation."""
    pixel_ablation_steps: int
    """Environment steps of each ablation run (short: where the cells part, not where they end)."""
    vector_learner_runs: int
    """Runs (seeds) of the vectorised learner, beyond the thesis (notebooks 03 and 06)."""
    vector_learner_steps: int
    """Environment steps of each on physical states (all arms together)."""
    pixel_vector_steps: int
    """Environment steps of each from pixels: the pixel learner's 500 000."""
    curve_points: int
    """Tests (of ``test_episodes`` episodes) and diagnostics along each of those runs, evenly spaced,
    the last at its end: the learning curve of its direct reach."""


SCALES: tuple[str, ...] = ("smoke", "quick", "full")

LADDER_RUNGS: int = 3
"""The rungs of the budget ladder: ``ladder_batches`` and ``ladder_steps`` give one number each."""

_VALUES: dict[str, tuple[Any, Any, Any]] = {
    # field: (smoke, quick, full); what each means is in Profile's docstrings above
    "seed": (0, 0, 0),
    "unasked_core_hours": (math.inf, math.inf, 0.1),
    "reference_episodes": (20, 500, 1000),
    "constant_action_grid": (5, 21, 41),
    "constant_action_episodes": (8, 100, 200),
    "throughput_seconds": (0.2, 2.0, 5.0),
    "throughput_batch": (256, 4096, 4096),
    "renderer_agreement_states": (20, 300, 1000),
    "dart_reference_episodes": (4, 200, 1000),
    "parallel_max_workers": (2, 16, 16),
    "parallel_seconds": (0.2, 2.0, 5.0),
    "fork_parent_mib": (64, 1024, 2048),
    "training_runs": (1, 1, 1),
    "training_steps": (1500, 100_000, 1_600_000),
    "training_workers": (2, 16, 16),
    "parallel_schedule": ('lockstep', 'processes', 'lockstep'),
    "speed_steps": (300, 3000, 10_000),
    "schedule_speed_steps": (400, 20_000, 50_000),
    "schedule_speed_pixel_steps": (100, 4000, 16_000),
    "pendulum_steps": (1200, 20_000, 50_000),
    # smoke's 10 test episodes: an untrained actor's run to the step limit, 1 000 steps each, took
    # most of a smoke pixel run's 30-50 s at 20 (training 12-19 s)
    "test_episodes": (10, 100, 100),
    "physical_runs": (2, 5, 15),
    "physical_steps": (1500, 200_000, 1_600_000),
    "inverse_episodes": (20, 200, 1000),
    "inverse_batches": (200, 50_000, 250_000),
    "inverse_batch_size": (100, 1000, 1000),
    "inverse_runs": (2, 3, 3),
    "inverse_tests": (2, 5, 5),
    "dart_inverse_tests": (2, 3, 3),
    "dart_test_episodes": (10, 500, 500),
    "walltime_steps": (1200, 30_000, 200_000),
    "diagnostic_steps": (500, 2000, 2000),
    "probe_states": (200, 2000, 2000),
    "sb3_steps": (300, 200_000, 1_600_000),
    "mujoco_runs": (1, 3, 5),
    "mujoco_steps": (600, 100_000, 1_000_000),
    "ablation_runs": (1, 5, 15),
    "ablation_steps": (1000, 30_000, 200_000),
    "ablation_workers": (2, 4, 16),
    "memory_episodes": (2, 1000, 1000),
    "memory_heldout_episodes": (1, 20, 20),
    "pretrain_runs": (1, 1, 2),
    "pretrain_batches": (20, 3000, 100_000),
    "hybrid_runs": (2, 3, 3),
    # smoke's 1 200 steps: 200 updates after the 1 000 warm-up steps, enough to check that they run;
    # at 1 500 an end-to-end DDPG run spent 58 of its 89 s (one core) in its 500 updates on frames
    "hybrid_steps": (1200, 100_000, 1_600_000),
    # the ladder climbs both budgets together: on CPU the thesis' 100 000 batches and 1.6 M steps are out of reach
    "ladder_batches": ((5, 10, 15), (3000, 10_000, 30_000), (3000, 10_000, 30_000)),
    "ladder_steps": ((1010, 1020, 1030), (100_000, 200_000, 400_000), (100_000, 200_000, 400_000)),
    "ladder_runs": (1, 3, 3),
    "dart_memory_episodes": (2, 100, 1000),
    "endtoend_runs": (1, 1, 1),
    "endtoend_steps": (1200, 30_000, 1_600_000),
    "endtoend_test_episodes": (10, 500, 500),
    # smoke: 500 updates (one every 2 steps after 2 000 random ones), enough to check that they run
    "pixel_learner_runs": (1, 3, 3),
    "pixel_learner_steps": (2500, 500_000, 500_000),
    "pixel_ablation_runs": (1, 3, 3),
    "pixel_ablation_steps": (2200, 50_000, 100_000),
    # smoke: a few vector steps of updates after the 5 000 random warm-up steps, enough to check that they run
    "vector_learner_runs": (1, 3, 3),
    "vector_learner_steps": (6000, 600_000, 600_000),
    "pixel_vector_steps": (6000, 500_000, 500_000),
    "curve_points": (1, 10, 10),
}

PROFILES: dict[str, Profile] = {name: Profile(name=name, **{field: values[i] for field, values in _VALUES.items()})
                                for i, name in enumerate(SCALES)}


def parse_settings(items: list[str], not_text: Mapping[str, str] | None = None) -> dict[str, Any]:
    """``NAME=VALUE`` settings of a command line (``--set``, both CLIs') as a dict: each value read as JSON
    (``5``, ``2.5``, ``true``, ``[1, 2]``, ``"text"``), else kept as the text it is (``cuda``); the
    field it sets checks its type. ``ValueError`` for an item without ``=`` or a name, and for a
    value that is not JSON where ``not_text`` (name → what it expects) says the setting takes no text."""
    settings: dict[str, Any] = {}
    for item in items:
        name, equals, value = item.partition("=")
        if not equals or not name.isidentifier():
            raise ValueError(f"--set {item!r}; expected NAME=VALUE, e.g. --set physical_runs=5")
        try:
            settings[name] = json.loads(value)
        except json.JSONDecodeError as error:
            if not_text and name in not_text:
                raise ValueError(f"--set {item}: {value!r} is not JSON ({error.msg}), and {name} takes no text; "
                                 f"expected {not_text[name]}") from None
            settings[name] = value
    return settings


def profile_settings(profile: Profile, leave_out: frozenset[str] = frozenset()) -> list[str]:
    """The ``NAME=VALUE`` items of ``--set``, shell-quoted, that turn the profile of ``profile``'s name
    into ``profile``: the inverse of :func:`parse_settings`, fields in ``leave_out`` left out."""
    named, items = PROFILES[profile.name], []
    for field in fields(profile):
        value = getattr(profile, field.name)
        if field.name in leave_out or value == getattr(named, field.name):
            continue
        # text goes as it is, unless it would read back as JSON (the text "5" is not the number 5)
        as_text = isinstance(value, str) and not _reads_as_json(value)
        text = value if as_text else json.dumps(value, separators=(",", ":"))
        items.append(shlex.quote(f"{field.name}={text}"))
    return items


def _reads_as_json(text: str) -> bool:
    try:
        json.loads(text)
    except json.JSONDecodeError:
        return False
    return True


def profile_forms(profile: Profile) -> dict[str, str]:
    """What each of ``profile``'s settings that is not text expects, for :func:`parse_settings`."""
    return {f.name: f"JSON of type {type(value).__name__}, e.g. --set {f.name}={json.dumps(value)}"
            for f in fields(profile) if not isinstance(value := getattr(profile, f.name), str)}


def get_profile(name: str, **overrides: Any) -> Profile:
    """The profile ``name`` with single numbers replaced; ``None`` overrides are ignored.

    Raises ``ValueError`` naming the allowed profiles or fields, or the expected type.
    """
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; expected one of {sorted(PROFILES)}")
    profile = checked_replace(PROFILES[name], overrides, "profile parameter")
    for field in ("ladder_batches", "ladder_steps"):
        rungs = getattr(profile, field)
        if len(rungs) != LADDER_RUNGS or not all(type(n) is int and n > 0 for n in rungs):  # a bool is an int: refused
            raise ValueError(f"profile parameter {field}={rungs!r}; expected {LADDER_RUNGS} positive ints, one a rung")
    if profile.parallel_schedule not in CHOICES["schedule"]:
        raise ValueError(f"profile parameter parallel_schedule={profile.parallel_schedule!r}; "
                         f"expected one of {CHOICES['schedule']}")
    return profile


def as_profile(profile: str | Profile) -> Profile:
    """``profile`` itself, or the profile of that name."""
    return get_profile(profile) if isinstance(profile, str) else profile
