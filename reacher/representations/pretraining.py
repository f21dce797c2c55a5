"""Pretraining a state model on the random-action memory, and its held-out errors.

    memory = RandomActionMemory.load_or_build(MemorySpec(episodes=1000, background_noise=True), root)
    result = pretrain("autoencoder", memory, batches=100_000, seed=0, device="auto",
                      checkpoint="runs/ae-0.pt", mean_removal=True)
    heldout_errors(result.model, memory)

Batches of ``StateModelConfig.batch_size`` transitions are drawn uniformly from the memory's
training split (read by index from the memory-mapped files), Adam minimises the model's summed
losses. A pretraining that is interrupted resumes from its checkpoint (model, optimiser, the
batch generator, the loss curve) when started again with the same path; one that finished
returns its result at once.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from torch import nn
from tqdm.auto import tqdm

from reacher.learning.checkpoints import load_checkpoint, save_checkpoint
from reacher.device import resolve_device
from reacher.envs.kinematics import REACH
from reacher.profiles import StateModelConfig
from reacher.representations.memory import RandomActionMemory
from reacher.representations.building import build_state_model
from reacher.representations.models import angle_difference, as_input

LOSS_POINTS = 200
"""Points of the recorded loss curve (each the mean over its stretch of batches)."""


@dataclass
class PretrainingResult:
    """What :func:`pretrain` returns: the trained model (CPU, eval mode) and its loss curve."""

    model: nn.Module
    losses: pd.DataFrame
    """One row per stretch of batches: ``batch`` (its last), and each loss' mean over the stretch."""
    batches: int
    wall_time: float
    """Seconds of training, summed over resumptions."""

    @property
    def batches_per_second(self) -> float:
        return self.batches / self.wall_time if self.wall_time > 0 else float("nan")


def to_tensors(batch: dict[str, np.ndarray], device: torch.device) -> dict[str, torch.Tensor]:
    return {name: torch.from_numpy(value).to(device, non_blocking=True) for name, value in batch.items()}


def pretrain(kind: str, memory: RandomActionMemory, batches: int, seed: int = 0, device: str = "auto",
             checkpoint: str | Path | None = None, mean_removal: bool = False,
             config: StateModelConfig = StateModelConfig(), progress: bool = True,
             checkpoint_every: float = 30.0, teacher: nn.Module | None = None) -> PretrainingResult:
    """Train a fresh ``kind`` model (:data:`~reacher.representations.building.ALL_MODEL_KINDS`) for
    ``batches`` minibatches of the memory's training split. A model that reads each frame's
    successor (``needs_next_frames``) draws only transitions whose next frame is the same
    episode's; the pixel forward model learns the codes of ``teacher``, a trained pixel autoencoder."""
    if not (isinstance(batches, int) and not isinstance(batches, bool) and batches > 0):
        raise ValueError(f"batches={batches!r}; expected a positive int")
    device = resolve_device(device)
    torch.manual_seed(seed)
    model = build_state_model(kind, config, mean_removal, memory.mean_frame, memory.channels, teacher).to(device)
    optimizer = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=config.learning_rate)
    pool = memory.pair_indices(memory.train_indices) if model.needs_next_frames else memory.train_indices
    rng = np.random.default_rng([seed, 6, 2, 1])
    done, rows, wall_time = 0, [], 0.0
    saved = load_checkpoint(Path(checkpoint)) if checkpoint else None
    if saved is not None:
        if (saved["kind"], saved["config"], saved["mean_removal"]) != (kind, config, mean_removal):
            raise ValueError(f"checkpoint {checkpoint} holds a {saved['kind']} model with {saved['config']} "
                             f"(mean_removal={saved['mean_removal']}), not the {kind} model asked for")
        model.load_state_dict(saved["model"])
        optimizer.load_state_dict(saved["optimizer"])
        rng.bit_generator.state = saved["rng"]
        done, rows, wall_time = saved["batches"], saved["losses"], saved["wall_time"]

    def state() -> dict:
        return {"kind": kind, "config": config, "mean_removal": mean_removal, "model": model.state_dict(),
                "optimizer": optimizer.state_dict(), "rng": rng.bit_generator.state, "batches": done,
                "losses": rows, "wall_time": wall_time}

    stretch = max(1, math.ceil(batches / LOSS_POINTS))
    sums: dict[str, torch.Tensor] = {}  # tensors: reading a CUDA loss as a number every batch would stall
    model.train()
    bar = tqdm(total=batches, initial=done, desc=f"pretrain {kind}", unit="batch", disable=not progress)
    started, last_save = time.monotonic() - wall_time, time.monotonic()
    try:
        while done < batches:
            batch = to_tensors(memory.batch(pool[rng.integers(0, len(pool), config.batch_size)],
                                            next_frames=model.needs_next_frames), device)
            losses = model.losses(batch)
            loss = sum(losses.values())
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            done += 1
            for name, value in losses.items():
                sums[name] = sums.get(name, 0.0) + value.detach()
            if done % stretch == 0 or done == batches:
                count = done % stretch or stretch
                rows.append({"batch": done, **{name: float(total) / count for name, total in sums.items()}})
                sums = {}
                bar.set_postfix(**{name: f"{value:.3g}" for name, value in rows[-1].items() if name != "batch"})
                wall_time = time.monotonic() - started
                # saved only where a stretch ends, so a resumed curve has no half stretch
                if checkpoint and (time.monotonic() - last_save > checkpoint_every or done == batches):
                    save_checkpoint(Path(checkpoint), state())
                    last_save = time.monotonic()
            bar.update(1)
    finally:
        bar.close()
    wall_time = time.monotonic() - started
    return PretrainingResult(model.cpu().eval(), pd.DataFrame(rows), done, wall_time)


@torch.no_grad()
def predict(model: nn.Module, memory: RandomActionMemory, indices: np.ndarray, chunk: int = 1000,
            device: str | torch.device = "cpu") -> dict[str, np.ndarray]:
    """The model's predicted states (and next states for the forward model, reconstructions'
    squared errors for the autoencoder) on the transitions ``indices``, with the true ones."""
    device = torch.device(device)
    model = model.to(device).eval()
    out: dict[str, list[np.ndarray]] = {"states": [], "true_states": [], "reconstruction_mse": []}
    indices = np.sort(np.asarray(indices))
    for first in range(0, len(indices), chunk):
        batch = to_tensors(memory.batch(indices[first:first + chunk]), device)
        if model.kind == "forward":
            predicted, true = model.predict_next_states(batch["frames"], batch["actions"]), batch["next_states"]
        else:
            predicted, true = model.predict_states(batch["frames"]), batch["states"]
        out["states"].append(predicted.cpu().numpy())
        out["true_states"].append(true.cpu().numpy())
        if model.kind == "autoencoder":
            frames = batch["frames"].unsqueeze(1).float() / 255.0
            out["reconstruction_mse"].append(
                ((model.reconstruct(batch["frames"]) - frames) ** 2).mean((1, 2, 3)).cpu().numpy())
    return {name: np.concatenate(values) for name, values in out.items() if values}


def state_errors(predicted: np.ndarray, true: np.ndarray) -> dict[str, float]:
    """Mean errors of predicted physical states: each angle in degrees, on the circle (they wrap at
    ±180°), and the target's position as a fraction of the arm's reach."""
    angles = np.abs(angle_difference(torch.as_tensor(predicted[:, :2]), torch.as_tensor(true[:, :2])).numpy()) * 180.0
    target = np.linalg.norm(predicted[:, 2:] - true[:, 2:], axis=1) / REACH
    return {"shoulder_error_deg": float(angles[:, 0].mean()), "elbow_error_deg": float(angles[:, 1].mean()),
            "target_error_reach": float(target.mean())}


def _spread(indices: np.ndarray, count: int) -> np.ndarray:
    return indices[np.linspace(0, len(indices) - 1, count).astype(int)] if len(indices) > count else indices


def heldout_errors(model: nn.Module, memory: RandomActionMemory, max_frames: int = 20_000,
                   device: str | torch.device = "cpu") -> dict[str, float]:
    """:func:`state_errors` on (up to ``max_frames`` evenly spaced frames of) the held-out split,
    and the autoencoder's reconstruction MSE there (pixels in [0, 1]). The forward model's are
    those of its next-state prediction. A pixel-only model (thesis 6.3) gets
    :func:`pixel_heldout_errors` instead."""
    if not hasattr(model, "predict_states"):
        return pixel_heldout_errors(model, memory, max_frames, device)
    indices = _spread(memory.heldout_indices, max_frames)
    predicted = predict(model, memory, indices, device=device)
    errors = {"heldout_frames": len(indices), **state_errors(predicted["states"], predicted["true_states"])}
    if "reconstruction_mse" in predicted:
        errors["reconstruction_mse"] = float(predicted["reconstruction_mse"].mean())
    return errors


@torch.no_grad()
def encode_memory(model: nn.Module, memory: RandomActionMemory, indices: np.ndarray, chunk: int = 1000,
                  device: str | torch.device = "cpu") -> np.ndarray:
    """The model's codes (its RL state) of the frames ``indices`` (sorted)."""
    model = model.to(device).eval()
    indices = np.sort(np.asarray(indices))
    return np.concatenate(
        [model.encode(torch.from_numpy(np.asarray(memory.frames[indices[i:i + chunk]])).to(device)).cpu().numpy()
         for i in range(0, len(indices), chunk)])


def linear_probe_errors(model: nn.Module, memory: RandomActionMemory, max_frames: int = 20_000,
                        device: str | torch.device = "cpu") -> dict[str, float]:
    """How much of the physical state a model's code holds, linearly: least squares from the code
    (and a constant) to (cos, sin) of each angle and the target's x, y, fitted on up to
    ``max_frames`` training frames, then :func:`state_errors` on the held-out split (angles read
    back with atan2). The models never saw a state; this only measures what their code can tell."""
    def features(indices: np.ndarray) -> np.ndarray:
        codes = encode_memory(model, memory, indices, device=device).astype(np.float64)
        return np.hstack([codes, np.ones((len(codes), 1))])

    def targets(states: np.ndarray) -> np.ndarray:
        angles = states[:, :2].astype(np.float64) * np.pi
        return np.hstack([np.cos(angles), np.sin(angles), states[:, 2:]])

    train = np.sort(_spread(memory.train_indices, max_frames))
    heldout = np.sort(_spread(memory.heldout_indices, max_frames))
    weights, *_ = np.linalg.lstsq(features(train), targets(np.asarray(memory.states[train])), rcond=None)
    fitted = features(heldout) @ weights
    predicted = np.hstack([np.arctan2(fitted[:, 2:4], fitted[:, 0:2]) / np.pi, fitted[:, 4:6]])
    errors = state_errors(predicted.astype(np.float32), np.asarray(memory.states[heldout]))
    return {f"probe_{name}": value for name, value in errors.items()}


@torch.no_grad()
def pixel_heldout_errors(model: nn.Module, memory: RandomActionMemory, max_frames: int = 20_000,
                         device: str | torch.device = "cpu") -> dict[str, float]:
    """A pixel-only model's errors on (up to ``max_frames`` of) the held-out split, each beside the
    yardstick that a model which learnt nothing would reach, and :func:`linear_probe_errors`:

    - autoencoders: the reconstruction's MSE (pixels in [0, 1]) and the mean frame's; the VAE's KL
      divergence per frame and its code units that carry information (mean KL above 0.01 nats);
    - inverse model: the action's MSE, and that of always predicting no action (1/3 for uniform
      random actions);
    - forward model: the next code's MSE, and that of predicting the teacher's code of the current
      frame (the arm stays where it is)."""
    model = model.to(device).eval()
    errors: dict[str, float] = {}
    if model.needs_next_frames:
        indices = np.sort(_spread(memory.pair_indices(memory.heldout_indices), max_frames))
    else:
        indices = np.sort(_spread(memory.heldout_indices, max_frames))
    sums: dict[str, float] = {}
    kl_units = None
    for first in range(0, len(indices), 1000):
        batch = to_tensors(memory.batch(indices[first:first + 1000], next_frames=model.needs_next_frames), device)
        if model.kind in ("pixel_autoencoder", "vae"):
            frames = batch["frames"]
            true = as_input(frames)
            sums["reconstruction_mse"] = (sums.get("reconstruction_mse", 0.0)
                                          + float(((model.reconstruct(frames) - true) ** 2).mean((1, 2, 3)).sum()))
            mean = (model.mean_frame if model.mean_removal
                    else as_input(torch.from_numpy(memory.mean_frame * 255.0)[None]).to(device))
            sums["mean_frame_mse"] = sums.get("mean_frame_mse", 0.0) + float(((mean - true) ** 2).mean((1, 2, 3)).sum())
            if model.kind == "vae":
                units = model.kl_per_unit(frames) * len(frames)
                kl_units = units if kl_units is None else kl_units + units
        elif model.kind == "pixel_inverse":
            predicted = model.predict_actions(batch["frames"], batch["next_frames"])
            sums["action_mse"] = (sums.get("action_mse", 0.0)
                                  + float(((predicted - batch["actions"]) ** 2).mean(1).sum()))
            sums["no_action_mse"] = sums.get("no_action_mse", 0.0) + float((batch["actions"] ** 2).mean(1).sum())
        else:
            target = model.teacher.encode(batch["next_frames"])
            predicted = model.predict_next_codes(batch["frames"], batch["actions"])
            sums["next_code_mse"] = sums.get("next_code_mse", 0.0) + float(((predicted - target) ** 2).mean(1).sum())
            same = model.teacher.encode(batch["frames"])
            sums["unchanged_code_mse"] = (sums.get("unchanged_code_mse", 0.0)
                                          + float(((same - target) ** 2).mean(1).sum()))
    errors = {"heldout_frames": len(indices), **{name: total / len(indices) for name, total in sums.items()}}
    if kl_units is not None:
        per_unit = (kl_units / len(indices)).cpu().numpy()
        errors.update(kl=float(per_unit.sum()), active_units=int((per_unit > 0.01).sum()))
    return {**errors, **linear_probe_errors(model, memory, max_frames, device)}
