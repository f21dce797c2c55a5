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

from reacher.checkpoints import load_checkpoint, save_checkpoint
from reacher.device import resolve_device
from reacher.envs.planar import REACH
from reacher.profiles import StateModelConfig
from reacher.representations.memory import RandomActionMemory
from reacher.representations.models import angle_difference, build_state_model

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
             checkpoint_every: float = 30.0) -> PretrainingResult:
    """Train a fresh ``kind`` model (``"internal"``, ``"autoencoder"``, ``"forward"``) for ``batches``
    minibatches of the memory's training split."""
    if not (isinstance(batches, int) and not isinstance(batches, bool) and batches > 0):
        raise ValueError(f"batches={batches!r}; expected a positive int")
    device = resolve_device(device)
    torch.manual_seed(seed)
    model = build_state_model(kind, config, mean_removal, memory.mean_frame).to(device)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.learning_rate)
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
            batch = to_tensors(memory.batch(rng.integers(0, memory.train_size, config.batch_size)), device)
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
            out["reconstruction_mse"].append(((model.reconstruct(batch["frames"]) - frames) ** 2).mean((1, 2, 3)).cpu().numpy())
    return {name: np.concatenate(values) for name, values in out.items() if values}


def state_errors(predicted: np.ndarray, true: np.ndarray) -> dict[str, float]:
    """Mean errors of predicted physical states: each angle in degrees, on the circle (they wrap at
    ±180°), and the target's position as a fraction of the arm's reach."""
    angles = np.abs(angle_difference(torch.as_tensor(predicted[:, :2]), torch.as_tensor(true[:, :2])).numpy()) * 180.0
    target = np.linalg.norm(predicted[:, 2:] - true[:, 2:], axis=1) / REACH
    return {"shoulder_error_deg": float(angles[:, 0].mean()), "elbow_error_deg": float(angles[:, 1].mean()),
            "target_error_reach": float(target.mean())}


def heldout_errors(model: nn.Module, memory: RandomActionMemory, max_frames: int = 20_000,
                   device: str | torch.device = "cpu") -> dict[str, float]:
    """:func:`state_errors` on (up to ``max_frames`` evenly spaced frames of) the held-out split,
    and the autoencoder's reconstruction MSE there (pixels in [0, 1]). The forward model's are
    those of its next-state prediction."""
    indices = memory.heldout_indices
    if len(indices) > max_frames:
        indices = indices[np.linspace(0, len(indices) - 1, max_frames).astype(int)]
    predicted = predict(model, memory, indices, device=device)
    errors = {"heldout_frames": len(indices), **state_errors(predicted["states"], predicted["true_states"])}
    if "reconstruction_mse" in predicted:
        errors["reconstruction_mse"] = float(predicted["reconstruction_mse"].mean())
    return errors
