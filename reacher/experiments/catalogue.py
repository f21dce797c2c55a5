"""Every thesis experiment, declared once: what each table row trains and tests, on which
environment, and the protocol a profile gives it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from reacher.experiments.methods import DART, ENCODED, PIXELS, PLANAR, method_of
from reacher.learning.algorithms import THESIS_ALGORITHMS
from reacher.profiles import (
    FINE_KEYPOINT_MAPS, LADDER_RUNGS, PIXEL_LEARNER, VECTOR_LEARNER, VECTOR_PIXEL_LEARNER, Profile,
)


MUJOCO = "Reacher-v5"

BEYOND = "6.1, beyond the thesis"
"""The section of the extension rows: ideas and algorithms that came after the thesis, on its task."""


@dataclass(frozen=True)
class Experiment:
    """One row of a thesis table: what it trains (``method``), on which environment."""

    name: str
    """Folder of its records, and its key in :data:`EXPERIMENTS`."""
    label: str
    """Its row in the table (the thesis' wording where it has a row)."""
    method: str
    """A key of :data:`reacher.experiments.methods.METHODS`: a DDPG variant (``"ddpg"``,
    ``"distributed_ddpg"``, ``"async_ddpg"``, ...), ``"inverse_model"``, ``"pretrain"`` (a state model
    of thesis 6.2), ``"sb3_comparison"`` (our baseline and SB3's side by side), ``"sb3_td3"`` or
    ``"sb3_sac"`` (Stable-Baselines3's, beyond the thesis), or a reference policy: ``"random"``,
    ``"constant"``, ``"jacobian"``."""
    env_id: str = PLANAR
    thesis_section: str = "6.1"
    hyperparameters: tuple[tuple[str, Any], ...] = ()
    """A DDPG variant's hyperparameters that differ from :class:`reacher.profiles.Hyperparameters`."""
    budget: str = "physical"
    """A DDPG variant's runs, steps and workers: a key of :data:`reacher.experiments.methods.BUDGETS`."""
    state_model: tuple[tuple[str, Any], ...] = ()
    """A pretraining's model: ``kind``, ``background_noise`` and ``mean_removal``."""
    representation: str = ""
    """A DDPG variant on ``ENCODED``: the pretraining experiment whose models it observes through.
    Its runs use that experiment's models in turn, each for as many runs (``hybrid_runs`` at 6.2's budget)."""
    teacher: str = ""
    """A pretraining that learns another model's codes (thesis 6.3's pixel forward model): the
    pretraining experiment whose run ``i`` is run ``i``'s frozen teacher."""
    rung: int | None = None
    """A rung of the budget ladder (``budget="ladder"``): which of the profile's ``ladder_batches``
    and ``ladder_steps`` its pretraining and its runs take."""

    def protocol(self, profile: Profile) -> dict[str, Any]:
        """The numbers of one run of this experiment under ``profile`` (all that its result depends on):
        its method's (:meth:`Method.protocol <reacher.experiments.methods.Method.protocol>`), and on a
        state model the runs on all its pretraining's models and their background."""
        protocol = method_of(self.method).protocol(self, profile)
        if self.representation:
            protocol["runs"] = protocol["runs"] * profile.pretrain_runs
            protocol["background_noise"] = dict(EXPERIMENTS[self.representation].state_model)["background_noise"]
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
    Experiment("training_distributed_ddpg", "distributed DDPG", "distributed_ddpg", thesis_section="5.3",
               budget="training"),
    Experiment("training_async_ddpg", "asynchronous DDPG", "async_ddpg", thesis_section="5.3", budget="training"),
    # the external checks (docs/design.md §5): our baseline beside Stable-Baselines3's on Pendulum-v1, and
    # on Gymnasium's MuJoCo reacher, free software now
    Experiment("pendulum_sb3_check", "our DDPG and Stable-Baselines3's, Pendulum-v1", "sb3_comparison", "Pendulum-v1",
               "5.3, external check"),
    Experiment("mujoco_reacher_ddpg", "DDPG baseline, MuJoCo Reacher-v5", "ddpg", MUJOCO, "5.3, external check",
               budget="mujoco"),
    Experiment("mujoco_reacher_sb3_td3", "TD3 (Stable-Baselines3), MuJoCo Reacher-v5", "sb3_td3", MUJOCO,
               "5.3, external check", budget="mujoco"),
    # beyond the thesis (notebook 04): what lifts the parallel variants' starved critics, and today's algorithms
    Experiment("beyond_distributed_ddpg_replay", "distributed DDPG with replay", "distributed_ddpg",
               thesis_section=BEYOND, hyperparameters=(("schedule", "lockstep"), ("worker_replay", 100_000))),
    Experiment("beyond_async_ddpg_replay", "asynchronous DDPG with replay", "async_ddpg",
               thesis_section=BEYOND, hyperparameters=(("schedule", "lockstep"), ("worker_replay", 100_000))),
    Experiment("beyond_ddpg_inverting", "DDPG baseline with inverting gradients", "ddpg",
               thesis_section=BEYOND, hyperparameters=(("actor_output", "inverting"),)),
    Experiment("beyond_async_ddpg_inverting", "asynchronous DDPG with inverting gradients", "async_ddpg",
               thesis_section=BEYOND, hyperparameters=(("schedule", "lockstep"), ("actor_output", "inverting"))),
    Experiment("beyond_sb3_td3", "TD3 (Stable-Baselines3)", "sb3_td3", thesis_section=BEYOND, budget="sb3"),
    Experiment("beyond_sb3_sac", "SAC (Stable-Baselines3)", "sb3_sac", thesis_section=BEYOND, budget="sb3"),
    Experiment("beyond_vectorised_ddpg", "vectorised DDPG (32 arms, one learner)", "vectorised_ddpg",
               thesis_section=BEYOND, hyperparameters=tuple(VECTOR_LEARNER.items()), budget="vector_learner"),
]}

HYBRID_BEYOND = "6.2, beyond the thesis"
"""The section of 6.2's rows learnt by distributed DDPG with per-worker replay (lockstep), the
learner that reaches best on physical states at these budgets, beside the thesis' DDPG-baseline rows."""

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
on its output (``hybrid_<name>``), and, beyond the thesis, distributed DDPG with replay
(``hybrid_replay_<name>``); their label is "<experiment>, background <enabled>"."""
for _name, (_experiment, _enabled, _kind, _background, _mean) in STATE_MODELS.items():
    _label = f"{_experiment}, background {_enabled}"
    EXPERIMENTS[f"pretrain_{_name}"] = Experiment(
        f"pretrain_{_name}", _label, "pretrain", thesis_section="6.2, pretraining",
        state_model=(("kind", _kind), ("background_noise", _background), ("mean_removal", _mean)))
    EXPERIMENTS[f"hybrid_{_name}"] = Experiment(
        f"hybrid_{_name}", _label, "ddpg", ENCODED, "6.2", budget="hybrid", representation=f"pretrain_{_name}")
    EXPERIMENTS[f"hybrid_replay_{_name}"] = Experiment(
        f"hybrid_replay_{_name}", f"{_label} (distributed DDPG with replay)", "distributed_ddpg", ENCODED,
        HYBRID_BEYOND, hyperparameters=(("schedule", "lockstep"), ("worker_replay", 100_000)), budget="hybrid",
        representation=f"pretrain_{_name}")

LADDER_MODEL = "autoencoder_clean"
"""The 6.2 row the thesis scores best (90 %) and the budget ladder climbs: pretraining batches and
the DDPG baseline's steps together, ``ladder_pretrain_<rung>`` and ``ladder_<rung>``, so that a
reader sees whether 6.2's gap to the thesis is the budget."""
for _rung in range(LADDER_RUNGS):
    _experiment, _enabled, _kind, _background, _mean = STATE_MODELS[LADDER_MODEL]
    _label = f"{_experiment}, background {_enabled}, rung {_rung + 1}"
    EXPERIMENTS[f"ladder_pretrain_{_rung}"] = Experiment(
        f"ladder_pretrain_{_rung}", _label, "pretrain", thesis_section="6.2, budget ladder", budget="ladder",
        state_model=(("kind", _kind), ("background_noise", _background), ("mean_removal", _mean)), rung=_rung)
    EXPERIMENTS[f"ladder_{_rung}"] = Experiment(
        f"ladder_{_rung}", _label, "ddpg", ENCODED, "6.2, budget ladder", budget="ladder",
        representation=f"ladder_pretrain_{_rung}", rung=_rung)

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
    _model = ((("kind", _kind), ("background_noise", False), ("mean_removal", _mean))
              + ((("env", _env),) if _env != "planar" else ()))
    EXPERIMENTS[f"pretrain_pixels_{_name}"] = Experiment(
        f"pretrain_pixels_{_name}", _label, "pretrain", thesis_section="6.3, pretraining", state_model=_model,
        teacher=f"pretrain_pixels_{_teacher}" if _teacher else "")
    if _env == "planar":
        EXPERIMENTS[f"pixels_{_name}"] = Experiment(
            f"pixels_{_name}", _label, "ddpg", ENCODED, "6.3", budget="hybrid",
            representation=f"pretrain_pixels_{_name}")

ENDTOEND: dict[str, str] = {
    "async_ddpg": "end-to-end asynchronous DDPG", "distributed_ddpg": "end-to-end distributed DDPG",
    "ddpg": "end-to-end DDPG baseline", "drq_ddpg": "end-to-end DDPG baseline, random shifts (DrQ)",
}
"""Thesis 6.3's end-to-end rows: each variant learns on ``PIXELS`` (the planar reacher observing
its grey frames only) with two conv layers in front of actor and critic
(:class:`reacher.learning.networks.ConvFront`); the last row is beyond the thesis."""
for _method, _label in ENDTOEND.items():
    EXPERIMENTS[f"endtoend_{_method}"] = Experiment(f"endtoend_{_method}", _label, _method, PIXELS, "6.3",
                                                    budget="endtoend")

PIXEL_BEYOND = "6.3, beyond the thesis"
"""The section of the pixel learner that reaches and of its ablation."""
EXPERIMENTS["endtoend_shared_encoder_ddpg"] = Experiment(
    "endtoend_shared_encoder_ddpg", "end-to-end shared-encoder DDPG", "shared_encoder_ddpg", PIXELS, PIXEL_BEYOND,
    hyperparameters=tuple(PIXEL_LEARNER.items()), budget="pixel_learner")
SHARED_ENDTOEND: dict[str, str] = {
    "async_ddpg": "end-to-end asynchronous DDPG, shared encoder and replay",
    "distributed_ddpg": "end-to-end distributed DDPG, shared encoder and replay",
}
"""The thesis' end-to-end parallel variants with what the corner probe found (``endtoend_shared_<method>``):
lockstep, one conv front shared by actor and critic and trained by the critic's loss (the actor on
its features detached), centred frames, a Linear → 50 + LayerNorm + tanh trunk per head, and
per-worker replay of uint8 frames (10 000 transitions each: 16 workers' frames take 1.3 GB); at
the listings' end-to-end budget, beside their rows (``endtoend_<method>``, which stay as they are)."""
for _method, _label in SHARED_ENDTOEND.items():
    EXPERIMENTS[f"endtoend_shared_{_method}"] = Experiment(
        f"endtoend_shared_{_method}", _label, _method, PIXELS, PIXEL_BEYOND, budget="endtoend",
        hyperparameters=(("schedule", "lockstep"), ("encoder", "shared"), ("centred_input", True),
                         ("trunk_features", 50), ("worker_replay", 10_000)))
EXPERIMENTS["endtoend_vectorised_ddpg_utd4"] = Experiment(
    "endtoend_vectorised_ddpg_utd4", "end-to-end vectorised DDPG (32 arms, keypoint encoder, 4 updates a vector step)",
    "vectorised_ddpg", PIXELS, PIXEL_BEYOND, hyperparameters=tuple(VECTOR_PIXEL_LEARNER.items()), budget="pixel_vector")
EXPERIMENTS["endtoend_vectorised_ddpg_fine"] = Experiment(
    "endtoend_vectorised_ddpg_fine",
    "end-to-end vectorised DDPG (32 arms, keypoints on finer maps, 4 updates a vector step)",
    "vectorised_ddpg", PIXELS, PIXEL_BEYOND, budget="pixel_vector",
    hyperparameters=tuple({**VECTOR_PIXEL_LEARNER, "conv_layers": FINE_KEYPOINT_MAPS}.items()))
# the learner's first values (2 updates a vector step), its records kept under their key and their label
EXPERIMENTS["endtoend_vectorised_ddpg"] = Experiment(
    "endtoend_vectorised_ddpg", "end-to-end vectorised DDPG (32 arms, keypoint encoder)",
    "vectorised_ddpg", PIXELS, PIXEL_BEYOND, budget="pixel_vector",
    hyperparameters=tuple({**VECTOR_PIXEL_LEARNER, "updates_per_step": 2}.items()))
PIXEL_ABLATION: dict[str, tuple[str, dict[str, Any]]] = {
    "full": ("all of it", {}),
    "separate": ("separate fronts (the actor's trained through ∂Q/∂a, as the thesis')", {"encoder": "separate"}),
    "no_trunk": ("no LayerNorm + tanh trunk", {"trunk_features": 0}),
    "one_step": ("one-step returns", {"n_step": 1}),
    "no_shift": ("no random shifts", {"augmentation_pad": 0}),
    "tanh": ("tanh output (no inverting gradients)", {"actor_output": "tanh"}),
}
"""The ablation of the pixel learner at a short budget: cell → (label, what it turns off in
:data:`reacher.profiles.PIXEL_LEARNER`)."""
for _cell, (_label, _changes) in PIXEL_ABLATION.items():
    EXPERIMENTS[f"pixel_ablation_{_cell}"] = Experiment(
        f"pixel_ablation_{_cell}", _label, "shared_encoder_ddpg", PIXELS, "6.3, ablation",
        hyperparameters=tuple({**PIXEL_LEARNER, **_changes}.items()), budget="pixel_ablation")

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

for _variant in THESIS_ALGORITHMS:
    for _cell, (_label, _changes) in ABLATION_CELLS.items():
        if _variant != "ddpg" or _cell in ABLATION_BASELINE_CELLS:
            EXPERIMENTS[f"ablation_{_variant}_{_cell}"] = Experiment(
                f"ablation_{_variant}_{_cell}", _label, _variant, thesis_section="6.1, ablation",
                hyperparameters=tuple({**ABLATION_BASE, **_changes}.items()), budget="ablation")
