"""Protocol numbers, one place for all of them: the ``smoke``, ``quick`` and ``full`` profiles.

``full`` is the thesis' protocol, ``quick`` the largest run that a 2-core laptop finishes in hours
while the effect still shows, ``smoke`` checks that everything runs in seconds. A notebook asks for
a profile by name and may override any single number of it::

    cfg = get_profile("quick", reference_episodes=100)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any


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
    not name one: ``"processes"`` where the committed records were made so, ``"lockstep"`` at
    ``full`` (the thesis' budget is affordable on a few cores only so)."""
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


PROFILES: dict[str, Profile] = {
    "smoke": Profile(
        name="smoke",
        seed=0,
        unasked_core_hours=float("inf"),
        reference_episodes=20,
        constant_action_grid=5,
        constant_action_episodes=8,
        throughput_seconds=0.2,
        throughput_batch=256,
        renderer_agreement_states=20,
        dart_reference_episodes=4,
        parallel_max_workers=2,
        parallel_seconds=0.2,
        fork_parent_mib=64,
        training_runs=1,
        training_steps=1500,
        training_workers=2,
        parallel_schedule="processes",
        speed_steps=300,
        schedule_speed_steps=400,
        schedule_speed_pixel_steps=100,
        pendulum_steps=1200,
        test_episodes=20,
        physical_runs=2,
        physical_steps=1500,
        inverse_episodes=20,
        inverse_batches=200,
        inverse_batch_size=100,
        inverse_runs=2,
        inverse_tests=2,
        dart_inverse_tests=2,
        dart_test_episodes=10,
        walltime_steps=1200,
        mujoco_runs=1,
        mujoco_steps=600,
        diagnostic_steps=500,
        ablation_runs=1,
        ablation_steps=1000,
        ablation_workers=2,
        memory_episodes=2,
        memory_heldout_episodes=1,
        pretrain_runs=1,
        pretrain_batches=20,
        hybrid_runs=2,
        hybrid_steps=1500,
        dart_memory_episodes=2,
        endtoend_runs=1,
        endtoend_steps=1500,
        endtoend_test_episodes=20,
    ),
    "quick": Profile(
        name="quick",
        seed=0,
        unasked_core_hours=float("inf"),
        reference_episodes=500,
        constant_action_grid=21,
        constant_action_episodes=100,
        throughput_seconds=2.0,
        throughput_batch=4096,
        renderer_agreement_states=300,
        dart_reference_episodes=200,
        parallel_max_workers=16,
        parallel_seconds=2.0,
        fork_parent_mib=1024,
        training_runs=1,
        training_steps=100000,
        training_workers=16,
        parallel_schedule="processes",
        speed_steps=3000,
        schedule_speed_steps=20000,
        schedule_speed_pixel_steps=4000,
        pendulum_steps=20000,
        test_episodes=100,
        physical_runs=5,
        physical_steps=200000,
        inverse_episodes=200,
        inverse_batches=50000,
        inverse_batch_size=1000,
        inverse_runs=3,
        inverse_tests=5,
        dart_inverse_tests=3,
        dart_test_episodes=500,
        walltime_steps=30000,
        mujoco_runs=3,
        mujoco_steps=100000,
        diagnostic_steps=2000,
        ablation_runs=5,
        ablation_steps=30000,
        ablation_workers=4,
        memory_episodes=1000,
        memory_heldout_episodes=20,
        pretrain_runs=1,
        pretrain_batches=3000,
        hybrid_runs=3,
        hybrid_steps=100000,
        dart_memory_episodes=100,
        endtoend_runs=1,
        endtoend_steps=30000,
        endtoend_test_episodes=500,
    ),
    "full": Profile(
        name="full",
        seed=0,
        unasked_core_hours=0.1,
        reference_episodes=1000,
        constant_action_grid=41,
        constant_action_episodes=200,
        throughput_seconds=5.0,
        throughput_batch=4096,
        renderer_agreement_states=1000,
        dart_reference_episodes=1000,
        parallel_max_workers=16,
        parallel_seconds=5.0,
        fork_parent_mib=2048,
        training_runs=1,
        training_steps=1600000,
        training_workers=16,
        parallel_schedule="lockstep",
        speed_steps=10000,
        schedule_speed_steps=50000,
        schedule_speed_pixel_steps=16000,
        pendulum_steps=50000,
        test_episodes=100,
        physical_runs=15,
        physical_steps=1600000,
        inverse_episodes=1000,
        inverse_batches=250000,
        inverse_batch_size=1000,
        inverse_runs=3,
        inverse_tests=5,
        dart_inverse_tests=3,
        dart_test_episodes=500,
        walltime_steps=200000,
        mujoco_runs=5,
        mujoco_steps=1000000,
        diagnostic_steps=2000,
        ablation_runs=15,
        ablation_steps=200000,
        ablation_workers=16,
        memory_episodes=1000,
        memory_heldout_episodes=20,
        pretrain_runs=2,
        pretrain_batches=100000,
        hybrid_runs=3,
        hybrid_steps=1600000,
        dart_memory_episodes=1000,
        endtoend_runs=1,
        endtoend_steps=1600000,
        endtoend_test_episodes=500,
    ),
}


@dataclass(frozen=True)
class Hyperparameters:
    """Hyperparameters of the three DDPG variants.

    The first six are the thesis' tab:hyperparameters; the baseline's others follow keras-rl's
    DDPGAgent, which the thesis used. Network sizes were only drawn in the thesis (the figures
    are lost), so they are Lillicrap et al.'s. Where each value comes from:
    :data:`HYPERPARAMETER_SOURCES`. The settings the thesis leaves open (``ou_reset``,
    ``actor_output``, ``stored_action``, ``actor_delay_steps``) were measured in notebook 04's
    ablation (quick profile: 5 seeds per cell, 30 000 steps, 4 workers): none of them takes the
    parallel variants out of the corner policies, so the defaults are keras-rl's.
    """

    tau: float = 0.001
    """Update rate of the target networks."""
    critic_learning_rate: float = 1e-4
    actor_learning_rate: float = 1e-4
    gamma: float = 0.97
    """Discount factor."""
    critic_l2: float = 0.02
    """Weight penalty on the critic's weights into its output neuron."""
    max_episode_steps: int = 1000
    # the baseline (keras-rl semantics)
    replay_size: int = 100_000
    batch_size: int = 32
    warmup_steps: int = 1000
    """Steps before the first update of actor and critic."""
    random_warmup: bool = False
    """Act uniformly at random during the warm-up (SB3's ``learning_starts``) instead of with the
    actor and its noise (keras-rl's, the thesis' baseline)."""
    ou_theta: float = 0.15
    ou_sigma: float = 0.3
    ou_dt: float = 0.01
    ou_reset: str = "random"
    """Where the exploration noise starts each episode: ``"random"``, drawn from 𝒩(μ, σ²) as
    keras-rl's ``OrnsteinUhlenbeckProcess.reset_states`` does, or ``"zero"`` (μ, as Lillicrap et
    al. and Stable-Baselines3). The thesis does not say. Measured (ablation, distributed DDPG):
    0.29 success / 733 mean steps with ``"random"``, 0.48 / 653 with ``"zero"``, within the
    spread of 5 seeds (SD 0.05 / 50 and 0.24 / 100); runs end at a corner either way."""
    # networks
    actor_hidden: tuple[int, ...] = (400, 300)
    critic_hidden: tuple[int, ...] = (400, 300)
    actor_output: str = "tanh"
    """The actor's last activation: ``"tanh"`` or ``"linear"`` (the environment clips). The thesis
    never says "tanh"; keras-rl's DDPG example with Lillicrap's 400-300 networks ends in tanh, its
    Pendulum example (16-unit networks) is linear. Measured (ablation, distributed DDPG): linear
    with the unclipped action stored 0.35 / 705, tanh 0.35 / 708; a linear actor leaves the
    action square instead (|μ| up to hundreds), and the runs end at a corner either way."""
    stored_action: str = "unclipped"
    """What the memory (replay or worker buffer) keeps of μ(s) + ε𝒩: ``"unclipped"``, as keras-rl's
    DDPGAgent stores its ``recent_action`` and clips only on the way to the environment (thesis
    5.1.1: the environment clips), or ``"clipped"`` to [-1, 1], the action the arm performs.
    Measured (ablation, distributed DDPG): unclipped 0.35 / 708, clipped 0.48 / 653, within the
    spread of 5 seeds; unclipped storage delays the saturation (asynchronous, 2 000 steps: no
    state saturated against 90–100 %) but does not prevent it."""
    # the distributed and the asynchronous variant
    workers: int = 16
    update_every: int = 5
    """Steps between updates of a worker, and the n of the asynchronous variant's n-step returns."""
    max_gradient_norm: float = 10.0
    """The asynchronous variant clips each worker's accumulated gradients to this norm, and skips
    non-finite ones, before its lock-free update (as A3C did; without it, one of our quick runs
    diverged to NaN). The listing has no such line."""
    actor_delay_steps: int = 0
    """Steps (the global T of the parallel variants) during which only the critic is updated and
    the actor waits, like keras-rl's ``nb_steps_warmup_actor`` beyond ``warmup_steps``. Not in the
    thesis' listings; measured (ablation, distributed DDPG, 10 000 steps of delay): 0.30 / 763:
    the critic learns too little in the meantime for the actor to start better."""
    exploration_scales: tuple[float, float] = (0.2, 1.0)
    """Worker i's ε is spaced evenly over this range (A3C's idea: each explores differently; Chosen)."""
    schedule: str = "processes"
    """How the parallel variants' workers run: ``"processes"``, one spawned process each as the
    thesis' threads, interleaved as the operating system schedules them; or ``"lockstep"``, all
    of them in one process, their environments stepped as one batch and their updates made one
    after another in rank order (one fixed, reproducible interleaving of the listings, on CPU or
    CUDA; :mod:`reacher.algorithms.lockstep`)."""

    def __post_init__(self) -> None:
        for name, allowed in CHOICES.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"hyperparameter {name}={getattr(self, name)!r}; expected one of {allowed}")

    def exploration_scale(self, worker: int) -> float:
        low, high = self.exploration_scales
        return low if self.workers == 1 else low + (high - low) * worker / (self.workers - 1)


@dataclass(frozen=True)
class StateModelConfig:
    """Sizes and training settings of the state models of thesis 6.2 (:mod:`reacher.representations`).

    The thesis' architecture figures are lost; it names 2 convolutional layers and one fully
    connected hidden layer for the internal model, a 30-unit code for the autoencoder and 10
    sigmoid units for the forward model, and batches of 250. The filter counts and the hidden
    width are ours, chosen by cost on a 2-core CPU (``bench/bench_state_models.py``): 2 × conv(16
    filters, 5×5, stride 2) + 128 hidden units instead of the 32 filters and 200 units of our first
    sketch keep the thesis' structure at a fraction of its cost per batch.
    """

    conv_filters: tuple[int, ...] = (16, 16)
    kernel_size: int = 5
    stride: int = 2
    hidden: int = 128
    """The internal and the forward model's fully connected hidden layer."""
    latent: int = 30
    """The autoencoder's code (30 units, as the thesis' full autoencoder in 6.3; docs/design.md §4)."""
    forward_code: int = 10
    """The forward model's sigmoid layer that depends on the frame alone (the thesis: 10)."""
    batch_size: int = 250
    learning_rate: float = 1e-3
    """Adam's (the thesis names Adam without its rate; Keras' default)."""


@dataclass(frozen=True)
class PixelNetworkConfig:
    """The two convolutional layers that replace the state input of actor and critic when the DDPG
    variants learn end to end from pixels (thesis 6.3: "Two convolutional layers were added to
    process the visual information both for the actor and the critic"; their sizes are lost). We
    take the state models' encoder (:class:`StateModelConfig`): 16 filters of 5×5, stride 2, twice."""

    conv_filters: tuple[int, ...] = (16, 16)
    kernel_size: int = 5
    stride: int = 2


CHOICES: dict[str, tuple[str, ...]] = {
    "ou_reset": ("zero", "random"),
    "actor_output": ("tanh", "linear"),
    "stored_action": ("clipped", "unclipped"),
    "schedule": ("processes", "lockstep"),
}
"""The allowed values of the hyperparameters that are a choice between named settings."""

THESIS_HYPERPARAMETERS = {
    "tau": "update rate for target networks τ",
    "critic_learning_rate": "learning rate critic",
    "actor_learning_rate": "learning rate actor",
    "gamma": "discount factor γ",
    "critic_l2": "weight penalty l2 (for critic weights to output neuron)",
    "max_episode_steps": "maximum number of steps per episode",
}
"""tab:hyperparameters: field of :class:`Hyperparameters` → the thesis' wording."""

HYPERPARAMETER_SOURCES: dict[str, str] = {
    **{name: "thesis (tab:hyperparameters)" for name in THESIS_HYPERPARAMETERS},
    **{name: "keras-rl's DDPGAgent (the thesis' baseline)" for name in
       ("replay_size", "batch_size", "warmup_steps", "ou_theta", "ou_sigma", "ou_dt")},
    "random_warmup": "Stable-Baselines3's learning_starts (off: keras-rl)",
    "actor_hidden": "Lillicrap et al. 2015 (the thesis' figure is lost)",
    "critic_hidden": "Lillicrap et al. 2015 (the thesis' figure is lost)",
    "ou_reset": "open in the thesis; measured (notebook 04, ablation)",
    "actor_output": "open in the thesis; measured (notebook 04, ablation)",
    "stored_action": "open in the thesis; measured (notebook 04, ablation)",
    "workers": "thesis (6.1: 16 threads)",
    "update_every": "thesis (lst:asyncDDPG, lst:asyncDDPGHogwild)",
    "max_gradient_norm": "ours (A3C's gradient clipping)",
    "actor_delay_steps": "ours (keras-rl's nb_steps_warmup_actor); measured (notebook 04, ablation)",
    "exploration_scales": "ours (A3C's per-thread exploration)",
    "schedule": "ours (the thesis ran threads; processes here, or one lockstep process)",
}
"""Where each hyperparameter's value comes from (the source column of tab:hyperparameters)."""

ADDED_HYPERPARAMETERS: tuple[str, ...] = ("schedule",)
"""Fields added to :class:`Hyperparameters` after the first records were committed. A run's key
hashes every hyperparameter; these leave the hash while they hold their default, so that adding
a field keeps every existing run's key (:func:`key_hyperparameters`). Append, never remove."""


def key_hyperparameters(hyperparameters: Hyperparameters) -> dict[str, Any]:
    """The hyperparameters as a run's key and config hold them: every field, less the
    :data:`ADDED_HYPERPARAMETERS` at their default."""
    values = dataclasses.asdict(hyperparameters)
    for name in ADDED_HYPERPARAMETERS:
        if values[name] == getattr(Hyperparameters, name):
            del values[name]
    return values


def _replaced(config: Any, overrides: dict[str, Any], what: str) -> Any:
    """``config`` (a frozen dataclass) with fields replaced, each checked for name, type and sign."""
    fields = {f.name for f in dataclasses.fields(config) if f.name != "name"}
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        if value is None:
            continue
        if key not in fields:
            raise ValueError(f"unknown {what} {key!r}; expected one of {sorted(fields)}")
        current = getattr(config, key)
        expected = type(current)
        if expected is tuple and isinstance(value, list):
            value = tuple(value)
        # bool is an int in Python; refuse it where a number is meant, and accept ints for floats.
        ok = isinstance(value, expected) and not (isinstance(value, bool) and expected is not bool)
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            value, ok = float(value), True
        if not ok:
            raise ValueError(f"{what} {key}={value!r} must be of type {expected.__name__}")
        # counts whose default is 0 (a seed, a delay) may be 0; every other number must be positive
        if expected in (int, float) and (value < 0 or (value == 0 and current != 0)):
            raise ValueError(f"{what} {key}={value!r} must be {'non-negative' if current == 0 else 'positive'}")
        changes[key] = value
    return dataclasses.replace(config, **changes)


def get_hyperparameters(**overrides: Any) -> Hyperparameters:
    """The thesis' hyperparameters with single values replaced (``ValueError`` names what is allowed)."""
    return _replaced(Hyperparameters(), overrides, "hyperparameter")


def get_profile(name: str, **overrides: Any) -> Profile:
    """The profile ``name`` with single numbers replaced; ``None`` overrides are ignored.

    Raises ``ValueError`` naming the allowed profiles or fields, or the expected type.
    """
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; expected one of {sorted(PROFILES)}")
    profile = _replaced(PROFILES[name], overrides, "profile parameter")
    if profile.parallel_schedule not in CHOICES["schedule"]:
        raise ValueError(f"profile parameter parallel_schedule={profile.parallel_schedule!r}; "
                         f"expected one of {CHOICES['schedule']}")
    return profile
