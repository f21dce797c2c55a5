"""The thesis' hyperparameters (tab:hyperparameters) and the configurations of the networks, with
the one checked way to replace a value of any of them."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any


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
    """The actor's last activation: ``"tanh"`` or ``"linear"`` (the environment clips), or, beyond
    the thesis, ``"inverting"``: linear, with Hausknecht & Stone's inverting gradients at the action
    bounds (:class:`reacher.learning.networks.InvertingGradients`). The thesis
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
    """How the parallel variants' workers run: ``"processes"``, one process each as the
    thesis' threads, interleaved as the operating system schedules them; or ``"lockstep"``, all
    of them in one process, their environments stepped as one batch and their updates made one
    after another in rank order (one fixed, reproducible interleaving of the listings, on CPU or
    CUDA; :mod:`reacher.learning.algorithms.lockstep`)."""
    worker_replay: int = 0
    """Beyond the thesis (Popov et al. 2017's replay for asynchronous DDPG): the transitions each
    parallel worker keeps in a replay memory of its own; 0, the listings, keeps none. With a memory,
    each update (still every ``update_every`` steps) learns from ``update_every × batch_size``
    transitions drawn from it, so that sample-gradients per environment step equal the baseline's,
    and their targets come from the target networks when drawn. Lockstep schedule only."""
    # beyond the thesis: the pixel learner that reaches (SharedEncoderDDPG; its values: PIXEL_LEARNER)
    encoder: str = "separate"
    """From frames: ``"separate"``, each network its own conv front, the actor's trained through
    ∂Q/∂a only (the thesis' 6.3); or ``"shared"``, one encoder trained by the critic's loss alone, the
    actor on its features detached (Yarats et al. 2021, DrQ-v2). With separate fronts every pixel
    actor here ended at a corner: features that barely differ across frames and a ∂Q/∂a of one
    sign drive all states into one tanh corner within a few hundred updates."""
    conv_layers: tuple[tuple[int, int, int], ...] = ((16, 5, 2), (16, 5, 2))
    """(filters, kernel, stride) of each conv layer in front of the networks that learn from frames
    ('same' padding, ReLU). Thesis 6.3: "Two convolutional layers were added to process the visual
    information both for the actor and the critic"; their sizes are lost, so we take the state
    models' encoder (:class:`StateModelConfig`): 16 filters of 5×5, stride 2, twice."""
    centred_input: bool = False
    """Frames scaled to x/255 − 0.5 instead of x/255 (DrQ-v2): frames are 97 % black, so their
    uncentred inputs give every first-layer unit nearly the same offset on every frame."""
    trunk_features: int = 0
    """0: the heads read the conv features as they are; else a Linear → ``trunk_features`` +
    LayerNorm + tanh trunk in front of each head (DrQ-v2's 50), which normalises the features'
    scale across frames."""
    n_step: int = 1
    """Returns summed over n steps before bootstrapping (DrQ-v2: 3)."""
    exploration: str = "ou"
    """``"ou"``: the Ornstein-Uhlenbeck noise above; ``"gaussian"``: 𝒩(0, σ²) per step, σ decaying
    linearly over ``exploration_decay_steps`` from the first to the second of ``gaussian_sigma``
    (DrQ-v2's schedule): decorrelated in one step, where OU's 667-step correlation time is nearly
    one offset per episode."""
    gaussian_sigma: tuple[float, float] = (1.0, 0.1)
    exploration_decay_steps: int = 100_000
    twin_critics: bool = False
    """Two critics, the target the smaller of their values, the target action smoothed by
    clipped 𝒩(0, 0.2²) noise (Fujimoto et al. 2018, TD3; DrQ-v2 does both)."""
    augmentation_pad: int = 0
    """Random shifts of the minibatch's frames by up to this many pixels (DrQ; 0: none)."""
    conv_output: str = "flatten"
    """What the conv front gives: its maps flattened (``"flatten"``), or ``"keypoints"``: the expected
    image coordinates of each channel's spatial softmax (Levine et al. 2016), positions instead of pixels."""
    num_envs: int = 1
    """Arms stepped at once in one vector environment, feeding one replay memory (the vectorised learner)."""
    updates_per_step: int = 1
    """Updates of the vectorised learner per step of its vector environment (num_envs transitions)."""
    angle_input: str = "raw"
    """How the vectorised learner's networks read the planar state's two angles: ``"raw"``, as θ/π
    (the thesis' observation, which jumps from +1 to −1 where an angle wraps), or ``"cos_sin"``."""
    keypoint_temperature: float = 1.0
    """The keypoint encoder's softmax temperature at the start (then learnt). Near 1 the softmax
    over a fresh encoder's maps is nearly uniform and every keypoint sits near the image's centre;
    small, each keypoint starts on its map's brightest cells."""
    reconstruction_weight: float = 0.0
    """From frames: the weight of a spatial autoencoder's loss added to the critic's (Finn et al.
    2016, "Deep spatial autoencoders for visuomotor learning"): a linear decoder reconstructs the
    frame, pooled to half its side, from the encoder's keypoints, which pushes them onto what
    moves and where it is. Pixels only: no state is read. 0: none."""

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


CHOICES: dict[str, tuple[str, ...]] = {
    "ou_reset": ("zero", "random"),
    "actor_output": ("tanh", "linear", "inverting"),
    "stored_action": ("clipped", "unclipped"),
    "schedule": ("processes", "lockstep"),
    "encoder": ("separate", "shared"),
    "exploration": ("ou", "gaussian"),
    "conv_output": ("flatten", "keypoints"),
    "angle_input": ("raw", "cos_sin"),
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
    "worker_replay": "beyond the thesis (Popov et al. 2017); off: the thesis' listings",
    "encoder": "beyond the thesis (DrQ-v2, Yarats et al. 2021); separate: the thesis' 6.3",
    "conv_layers": "thesis 6.3 (two conv layers; sizes ours, as the state models'); the pixel learner's: measured",
    "centred_input": "beyond the thesis (DrQ-v2's x/255 − 0.5)",
    "trunk_features": "beyond the thesis (DrQ-v2's Linear → 50 + LayerNorm + tanh)",
    "n_step": "beyond the thesis (DrQ-v2's 3-step returns; the asynchronous variant's n-step returns)",
    "exploration": "beyond the thesis (DrQ-v2's decaying Gaussian); ou: keras-rl's",
    "gaussian_sigma": "DrQ-v2 (1.0 → 0.1)",
    "exploration_decay_steps": "ours (DrQ-v2 decays over 500 000 frames; our budgets are shorter)",
    "twin_critics": "beyond the thesis (TD3, Fujimoto et al. 2018; DrQ-v2)",
    "augmentation_pad": "beyond the thesis (DrQ's random shift, 4 pixels)",
    "conv_output": "beyond the thesis (Levine et al. 2016's spatial soft-argmax); flatten: the thesis' 6.3",
    "num_envs": "beyond the thesis (FastTD3, Parallel Q-Learning: many environments, one learner)",
    "updates_per_step": "beyond the thesis (FastTD3's updates per vector step)",
    "angle_input": "beyond the thesis (cos and sin of each angle: no jump where it wraps); raw: the thesis' state",
    "keypoint_temperature": "beyond the thesis (Levine et al. 2016 learn it; the start is ours)",
    "reconstruction_weight": "beyond the thesis (Finn et al. 2016's spatial autoencoder, on pixels only)",
}
"""Where each hyperparameter's value comes from (the source column of tab:hyperparameters)."""

ADDED_HYPERPARAMETERS: tuple[str, ...] = (
    "schedule", "worker_replay", "encoder", "conv_layers", "centred_input", "trunk_features", "n_step",
    "exploration", "gaussian_sigma", "exploration_decay_steps", "twin_critics", "augmentation_pad",
    "conv_output", "num_envs", "updates_per_step", "angle_input", "reconstruction_weight",
    "keypoint_temperature")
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


PIXEL_LEARNER: dict[str, Any] = {
    # what the planning probe found (one encoder, trained by the critic, the actor on its features detached)
    "encoder": "shared", "centred_input": True, "trunk_features": 50,
    # the cheapest encoder measured on this CPU (bench/bench_pixel_learner.py): 4×4 patches at stride 4,
    # then 3×3 at stride 2; forward and backward on 64 frames cost a third of three 3×3 layers at stride 2
    "conv_layers": ((16, 4, 4), (32, 3, 2)),
    # heads of DrQ-v2's shape (the action joins at the input), narrower: the 4-dimensional task needs less
    "actor_hidden": (256, 256), "critic_hidden": (256, 256),
    # the critic's learning signal: n-step returns, twin critics, a larger batch than keras-rl's 32
    "n_step": 3, "twin_critics": True, "batch_size": 64, "gamma": 0.99, "critic_l2": 0.0,
    # DrQ-v2's rates and target speed; one update every 2 steps (its update_every_steps)
    "actor_learning_rate": 3e-4, "critic_learning_rate": 3e-4, "tau": 0.01, "update_every": 2,
    # decorrelated exploration that decays, after uniformly random warm-up steps (DrQ-v2's seed frames)
    "exploration": "gaussian", "random_warmup": True, "warmup_steps": 2000,
    "augmentation_pad": 4,
    # with tanh the shoulder's action sat at one bound on every probe frame within 250 updates and stayed
    # there (the arm spins); linear with inverting gradients keeps both actions inside and frame-dependent
    "actor_output": "inverting",
}
"""The hyperparameters of the pixel learner beyond the thesis (``SharedEncoderDDPG``) that differ
from :class:`Hyperparameters`; each field's source is in :data:`HYPERPARAMETER_SOURCES`, and notebook
06's ablation turns the ones that matter off one at a time."""

PIXEL_LEARNER_SOURCES: dict[str, str] = {
    "encoder": "DrQ-v2 (one encoder, trained by the critic); ablated: separate fronts",
    "centred_input": "DrQ-v2 (x/255 − 0.5)",
    "trunk_features": "DrQ-v2 (50); ablated: no trunk",
    "conv_layers": "ours: the cheapest encoder measured (bench/bench_pixel_learner.py); DrQ-v2 has four 3×3 layers "
                   "of 32",
    "actor_hidden": "DrQ-v2's shape (1024 wide there), narrower for a 4-dimensional task",
    "critic_hidden": "DrQ-v2's shape (1024 wide there), narrower for a 4-dimensional task",
    "n_step": "DrQ-v2 (3); ablated: one-step returns",
    "twin_critics": "TD3 and DrQ-v2",
    "batch_size": "at least 64 (DrQ-v2 256; 64 is a quarter of its cost per update here)",
    "gamma": "DrQ-v2 (0.99)",
    "critic_l2": "DrQ-v2 (none; the thesis' 0.01 held the critic's weights down)",
    "actor_learning_rate": "DrQ-v2 (1e-4 there; 3e-4 in DrQ and SAC-AE)",
    "critic_learning_rate": "DrQ-v2 (1e-4 there; 3e-4 in DrQ and SAC-AE)",
    "tau": "DrQ-v2 (0.01)",
    "update_every": "DrQ-v2 (update_every_steps 2)",
    "exploration": "DrQ-v2 (Gaussian noise whose σ decays)",
    "random_warmup": "DrQ-v2 (num_seed_frames: uniformly random actions)",
    "warmup_steps": "DrQ-v2 (4 000 seed frames, at action repeat 2: 2 000 steps)",
    "augmentation_pad": "DrQ and DrQ-v2 (random shift, 4 pixels); ablated: no shifts",
    "actor_output": "Hausknecht & Stone 2016 (DrQ-v2: tanh); measured (probes of the first updates); ablated: tanh",
}
"""Where each of :data:`PIXEL_LEARNER`'s values comes from."""


VECTOR_LEARNER: dict[str, Any] = {
    # many arms feeding one replay memory, several updates per vector step (FastTD3's shape, sized here)
    "num_envs": 32, "updates_per_step": 2, "batch_size": 256, "replay_size": 200_000,
    # the critic's learning signal: n-step returns, twin critics with a delayed actor (TD3)
    "n_step": 3, "twin_critics": True, "gamma": 0.99, "critic_l2": 0.0,
    # 1e-3 reached in about half the steps of 3e-4 (seed 0: 256 000 against 448 000)
    "actor_learning_rate": 1e-3, "critic_learning_rate": 1e-3, "tau": 0.01,
    # small networks: the state is 4 numbers; 128 wide costs a quarter of 256 per update
    "actor_hidden": (128, 128), "critic_hidden": (128, 128),
    # uniformly random warm-up, then arm i explores with its own fixed σ, spaced over this range
    "random_warmup": True, "warmup_steps": 5000, "exploration": "gaussian", "exploration_scales": (0.05, 0.5),
    # where θ1 wraps at ±π the raw state jumps from +1 to −1, and a policy of it chattered there (2 of 5 stalled arms)
    "angle_input": "cos_sin",
}
"""The vectorised learner's values on physical states (``VectorisedDDPG``); sources in
:data:`VECTOR_LEARNER_SOURCES`."""

VECTOR_PIXEL_LEARNER: dict[str, Any] = {
    **{name: value for name, value in VECTOR_LEARNER.items() if name != "angle_input"},  # frames have no angles
    # from frames: one encoder shared and trained by the critic (the pixel learner's), ending in keypoints
    # read by the heads as they are (seed 0 at 150 000 steps, 4×4 patches at stride 4: without the trunk and
    # at lr 1e-3 33 % success / 689 mean steps, with it at 3e-4 30 % / 736)
    "encoder": "shared", "centred_input": True, "trunk_features": 0,
    # overlapping 4×4 patches at stride 2, then 3×3 at stride 2 (17×17 maps), softmax starting sharp:
    # with the spatial autoencoder's loss, seed 0 at 150 000 steps: 47 % / 558, against 39 % / 653 with
    # 4×4 patches at stride 4 and a softmax starting at 1; its supervised ceiling 0.076 / 0.017 against 0.141 / 0.116.
    # 32 channels a layer (ceiling 0.056 / 0.010) took 2.0–2.4× the time and learnt no faster: seed 0, 4 updates,
    # 36 % / 660 mean steps at 100 000 steps against 47 % / 554 with 16 (33 % / 714 against 31 % / 718 at 50 000)
    "conv_layers": ((16, 4, 2), (16, 3, 2)), "conv_output": "keypoints", "keypoint_temperature": 0.05,
    "reconstruction_weight": 100.0,
    # a keypoint update costs ~25 ms at batch 128 and three times that at 256 (the softmax over the maps)
    "batch_size": 128,
    # the budget is counted in steps, and twice the updates learnt more from them: seed 0 with 4, 61 % / 425
    # mean steps at 150 000 steps and 67 % / 362 at 200 000, against 47 % / 558 at 150 000 with 2; twice
    # that again did not pay: with 8, seed 0 at 100 000 steps 39 % / 627 against 47 % / 554 with 4, at 1.5× the time
    "updates_per_step": 4,
}
"""The vectorised learner from pixels: :data:`VECTOR_LEARNER` with a keypoint encoder."""

FINE_KEYPOINT_MAPS: tuple[tuple[int, int, int], ...] = ((16, 4, 2), (16, 3, 1))
"""The keypoint encoder's second layer at stride 1: 33×33 maps instead of 17×17. Its failures sit next
to the target, where the success radius is 3.2 pixels, and finer maps localise better: its supervised
ceiling (bench/bench_encoder_localisation.py, 2 000 steps) is 0.046 / 0.0097 RMSE for gripper / target
against 0.076 / 0.017, at 1.66× the CPU time. Seed 0, 4 updates a vector step: 34 % / 679 mean steps at
50 000 steps and 58 % / 450 at 100 000, against 31 % / 718 and 47 % / 554, at 1.65× the time. Then it
stalled: 59 % / 437 at 247 680 steps, against the 17×17 learner's 67 % / 362 at 200 000, though its probe
error halved and its actor agreed with ∂r/∂a more at every distance; 34 of its 41 failures stall just
outside the success radius (bench/bench_encoder_localisation.py --checkpoint). At 500 000 steps its
record reads 79 % / 242.5, against the 17×17 learner's three seeds' 70.7 % / 330.5."""

VECTOR_LEARNER_SOURCES: dict[str, str] = {
    "num_envs": "measured on this CPU (bench/bench_vectorised_ddpg.py); FastTD3 runs 128–4 096",
    "updates_per_step": "measured on this CPU; FastTD3 2–8; from frames 4, measured against 2 and 8 (seed 0, "
                        "100 000 and 150 000 steps)",
    "batch_size": "measured on this CPU (FastTD3: 32 768 on a GPU)",
    "replay_size": "ours (200 000 transitions: every step of a 10-minute run)",
    "n_step": "FastTD3 and DrQ-v2 (3)", "twin_critics": "TD3 (Fujimoto et al. 2018)",
    "gamma": "DrQ-v2 and FastTD3 (0.99)", "critic_l2": "TD3 (none)",
    "actor_learning_rate": "TD3's 1e-3 (measured here against 3e-4: bench/bench_time_to_reach.py)",
    "critic_learning_rate": "TD3's 1e-3 (measured here against 3e-4: bench/bench_time_to_reach.py)",
    "tau": "DrQ-v2 (0.01)", "actor_hidden": "measured on this CPU (128 against 256 wide)",
    "critic_hidden": "measured on this CPU (128 against 256 wide)", "random_warmup": "SB3's learning_starts",
    "warmup_steps": "ours (5 000 steps: 156 vector steps of 32 arms)",
    "exploration": "FastTD3 (Gaussian noise, a fixed σ per environment)",
    "exploration_scales": "FastTD3 (σ from 0.001 to 0.4 across environments); ours 0.05–0.5",
    "angle_input": "ours: cos and sin of each angle (measured, seeds 0 and 1: 448 000 steps to reach against 896 000 "
                   "and 736 000 raw)",
    "encoder": "DrQ-v2 (one encoder trained by the critic), as the pixel learner",
    "centred_input": "DrQ-v2 (x/255 − 0.5)", "trunk_features": "measured here: none (0) against DrQ-v2's 50",
    "conv_layers": "measured here (bench/bench_encoder_localisation.py and seed 0 at 150 000 steps): overlapping 4×4 "
                   "patches at stride 2, then 3×3 at stride 2: 17×17 maps; 16 channels against 32 (seed 0, 100 000 "
                   "steps)",
    "keypoint_temperature": "measured here (bench/bench_encoder_localisation.py): 0.05 against 1",
    "reconstruction_weight": "Finn et al. 2016's spatial autoencoder; 100 measured here against 0 and 20 (seed 0)",
    "conv_output": "Levine et al. 2016 (spatial soft-argmax: positions for a reaching task)",
}
"""Where each of :data:`VECTOR_LEARNER`'s and :data:`VECTOR_PIXEL_LEARNER`'s values comes from."""


MAY_BE_ZERO: frozenset[str] = frozenset({"critic_l2"})
"""Numbers whose default is not 0 that 0 turns off (the thesis' weight penalty)."""


def checked_replace(config: Any, overrides: dict[str, Any], what: str) -> Any:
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
        if expected is tuple and isinstance(value, list):  # JSON's lists, nested ones too
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        # bool is an int in Python; refuse it where a number is meant, and accept ints for floats.
        ok = isinstance(value, expected) and not (isinstance(value, bool) and expected is not bool)
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            value, ok = float(value), True
        if not ok:
            raise ValueError(f"{what} {key}={value!r} must be of type {expected.__name__}")
        # counts whose default is 0 (a seed, a delay) may be 0; every other number must be positive
        if expected in (int, float) and (value < 0 or (value == 0 and current != 0 and key not in MAY_BE_ZERO)):
            raise ValueError(f"{what} {key}={value!r} must be {'non-negative' if current == 0 else 'positive'}")
        changes[key] = value
    return dataclasses.replace(config, **changes)


def get_hyperparameters(**overrides: Any) -> Hyperparameters:
    """The thesis' hyperparameters with single values replaced (``ValueError`` names what is allowed)."""
    return checked_replace(Hyperparameters(), overrides, "hyperparameter")


