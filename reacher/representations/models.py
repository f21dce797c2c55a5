"""The three state models of thesis 6.2, which turn a 64×64 frame into the state the DDPG learns on.

- :class:`InternalModel`: conv encoder → one fully connected hidden layer → the 4 physical states;
  its prediction is the RL state.
- :class:`StateAutoencoder`: conv encoder → a linear latent code (the RL state) → a
  transposed-conv decoder that reconstructs the frame; the physical states are a linear function
  of the code. With ``mean_removal`` the memory's mean frame is subtracted before the encoder and
  added back after the decoder.
- :class:`ForwardModel`: frame and action → the next physical states; its last layer that depends
  on the frame alone (``forward_code`` sigmoid units) is the RL state.

The thesis' architecture figures are lost; the sizes are :class:`StateModelConfig`'s, chosen
there. Frames enter as uint8 (N, 64, 64) or (N, 64, 64, 1) and are scaled to [0, 1] here, so a
caller never prepares them. Every model has ``encode(frames)``, the RL state, and
``predict_states(frames)``, the physical states it predicts (angles/π, target x, y).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import torch
from torch import nn

from reacher.profiles import StateModelConfig

if TYPE_CHECKING:
    import pandas as pd

MODEL_KINDS = ("internal", "autoencoder", "forward")
STATE_DIM = 4


def as_input(frames: torch.Tensor) -> torch.Tensor:
    """uint8 frames (N, H, W) or (N, H, W, 1) → float (N, 1, H, W) in [0, 1]."""
    if frames.dim() == 4 and frames.shape[-1] == 1:
        frames = frames[..., 0]
    if frames.dim() != 3:
        raise ValueError(f"frames of shape {tuple(frames.shape)}; expected (N, H, W) or (N, H, W, 1)")
    return frames.unsqueeze(1).to(torch.float32) * (1.0 / 255.0)


class ConvEncoder(nn.Module):
    """Convolutions (ReLU, stride 2, 'same' padding) and a flatten: (N, 1, S, S) → (N, features)."""

    def __init__(self, config: StateModelConfig, image_size: int = 64) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        channels = 1
        for filters in config.conv_filters:
            layers += [nn.Conv2d(channels, filters, config.kernel_size, config.stride, config.kernel_size // 2), nn.ReLU()]
            channels = filters
        self.net = nn.Sequential(*layers, nn.Flatten())
        side = image_size
        for _ in config.conv_filters:
            side = math.ceil(side / config.stride)
        self.output_shape = (channels, side, side)
        self.features = channels * side * side

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class ConvDecoder(nn.Module):
    """The encoder mirrored: (N, code) → fully connected → transposed convolutions → (N, 1, S, S), linear."""

    def __init__(self, config: StateModelConfig, encoder: ConvEncoder, code: int) -> None:
        super().__init__()
        self.shape = encoder.output_shape
        self.input = nn.Sequential(nn.Linear(code, encoder.features), nn.ReLU())
        filters = list(config.conv_filters)
        layers: list[nn.Module] = []
        for i in reversed(range(len(filters))):
            outputs = filters[i - 1] if i > 0 else 1
            layers.append(nn.ConvTranspose2d(filters[i], outputs, config.kernel_size, config.stride,
                                             config.kernel_size // 2, output_padding=config.stride - 1))
            if i > 0:
                layers.append(nn.ReLU())
        self.net = nn.Sequential(*layers)

    def forward(self, code: torch.Tensor) -> torch.Tensor:
        return self.net(self.input(code).view(-1, *self.shape))


class InternalModel(nn.Module):
    """Frame → conv encoder → ``hidden`` ReLU units → the 4 physical states (the RL state)."""

    kind = "internal"

    def __init__(self, config: StateModelConfig = StateModelConfig()) -> None:
        super().__init__()
        self.config = config
        self.encoder = ConvEncoder(config)
        self.head = nn.Sequential(nn.Linear(self.encoder.features, config.hidden), nn.ReLU(),
                                  nn.Linear(config.hidden, STATE_DIM))
        self.code_dim = STATE_DIM

    def predict_states(self, frames: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(as_input(frames)))

    def encode(self, frames: torch.Tensor) -> torch.Tensor:
        return self.predict_states(frames)

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {"state": state_loss(self.predict_states(batch["frames"]), batch["states"])}


class StateAutoencoder(nn.Module):
    """Frame → conv encoder → ``latent`` linear units (the RL state) → decoder → frame; the physical
    states are a linear function of the code. Loss: reconstruction MSE + state loss."""

    kind = "autoencoder"

    def __init__(self, config: StateModelConfig = StateModelConfig(), mean_removal: bool = False,
                 mean_frame: Any = None) -> None:
        super().__init__()
        self.config, self.mean_removal = config, mean_removal
        self.encoder = ConvEncoder(config)
        self.to_code = nn.Linear(self.encoder.features, config.latent)
        self.decoder = ConvDecoder(config, self.encoder, config.latent)
        self.to_states = nn.Linear(config.latent, STATE_DIM)
        side = 64
        mean = torch.zeros(1, 1, side, side) if mean_frame is None else torch.as_tensor(mean_frame).view(1, 1, side, side)
        self.register_buffer("mean_frame", mean.to(torch.float32))
        self.code_dim = config.latent

    def _centred(self, frames: torch.Tensor) -> torch.Tensor:
        x = as_input(frames)
        return x - self.mean_frame if self.mean_removal else x

    def encode(self, frames: torch.Tensor) -> torch.Tensor:
        return self.to_code(self.encoder(self._centred(frames)))

    def predict_states(self, frames: torch.Tensor) -> torch.Tensor:
        return self.to_states(self.encode(frames))

    def reconstruct(self, frames: torch.Tensor) -> torch.Tensor:
        """The decoded frame in [0, 1]-scale, (N, 1, S, S), with the mean added back where it was removed."""
        decoded = self.decoder(self.encode(frames))
        return decoded + self.mean_frame if self.mean_removal else decoded

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        centred = self._centred(batch["frames"])
        code = self.to_code(self.encoder(centred))
        return {"reconstruction": torch.mean((self.decoder(code) - centred) ** 2),
                "state": state_loss(self.to_states(code), batch["states"])}


class ForwardModel(nn.Module):
    """(frame, action) → next physical states. The frame passes the conv encoder and
    ``forward_code`` sigmoid units (the RL state); the action joins there, then ``hidden`` ReLU units."""

    kind = "forward"

    def __init__(self, config: StateModelConfig = StateModelConfig()) -> None:
        super().__init__()
        self.config = config
        self.encoder = ConvEncoder(config)
        self.to_code = nn.Sequential(nn.Linear(self.encoder.features, config.forward_code), nn.Sigmoid())
        self.head = nn.Sequential(nn.Linear(config.forward_code + 2, config.hidden), nn.ReLU(),
                                  nn.Linear(config.hidden, STATE_DIM))
        self.code_dim = config.forward_code

    def encode(self, frames: torch.Tensor) -> torch.Tensor:
        return self.to_code(self.encoder(as_input(frames)))

    def predict_next_states(self, frames: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([self.encode(frames), actions], dim=-1))

    def predict_states(self, frames: torch.Tensor) -> torch.Tensor:
        """The next states after a zero action: the arm does not move, so these are the current states."""
        return self.predict_next_states(frames, torch.zeros(len(frames), 2, device=frames.device))

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {"state": state_loss(self.predict_next_states(batch["frames"], batch["actions"]), batch["next_states"])}


def angle_difference(predicted: torch.Tensor, true: torch.Tensor) -> torch.Tensor:
    """predicted − true for angles/π, wrapped into [-1, 1): the short way round the circle."""
    return torch.remainder(predicted - true + 1.0, 2.0) - 1.0


def state_loss(predicted: torch.Tensor, true: torch.Tensor) -> torch.Tensor:
    """Mean squared error of the 4 physical states, the angles' measured on the circle: a state near
    the wrap at ±π costs nothing for being predicted on the other side of it."""
    angles = angle_difference(predicted[:, :2], true[:, :2])
    return (angles.pow(2).sum(-1) + (predicted[:, 2:] - true[:, 2:]).pow(2).sum(-1)).mean() / STATE_DIM


def build_state_model(kind: str, config: StateModelConfig = StateModelConfig(), mean_removal: bool = False,
                      mean_frame: Any = None) -> nn.Module:
    """A fresh model of ``kind`` (:data:`MODEL_KINDS`)."""
    if kind not in MODEL_KINDS:
        raise ValueError(f"unknown state model {kind!r}; expected one of {MODEL_KINDS}")
    if mean_removal and kind != "autoencoder":
        raise ValueError(f"mean_removal=True applies to the autoencoder, not to the {kind} model")
    if kind == "autoencoder":
        return StateAutoencoder(config, mean_removal, mean_frame)
    return InternalModel(config) if kind == "internal" else ForwardModel(config)


def save_state_model(model: nn.Module, path: Any) -> None:
    """Write the model whole (its kind, config and weights) through a temporary file and a rename."""
    from pathlib import Path

    from reacher.checkpoints import save_checkpoint

    save_checkpoint(Path(path), {"kind": model.kind, "config": model.config,
                                 "mean_removal": getattr(model, "mean_removal", False),
                                 "state_dict": model.state_dict()})


def load_state_model(path: Any, device: str | torch.device = "cpu") -> nn.Module:
    """A model written by :func:`save_state_model`, in eval mode on ``device``."""
    from pathlib import Path

    from reacher.checkpoints import load_checkpoint

    saved = load_checkpoint(Path(path))
    if saved is None:
        raise FileNotFoundError(f"no state model at {path}; its pretraining run writes it")
    model = build_state_model(saved["kind"], saved["config"], saved["mean_removal"])
    model.load_state_dict(saved["state_dict"])
    return model.to(device).eval()


def architecture_table(model: nn.Module, batch: int = 2) -> pd.DataFrame:
    """Every layer of ``model`` in the order a training step calls it (its ``losses`` on a dummy
    batch): name, type, output shape (without the batch) and parameters."""
    import pandas as pd

    rows: list[dict[str, Any]] = []
    hooks = []
    for name, module in model.named_modules():
        if not list(module.children()):  # leaves only
            def record(module: nn.Module, inputs: Any, output: torch.Tensor, name: str = name) -> None:
                rows.append({"layer": name, "type": type(module).__name__, "output shape": tuple(output.shape[1:]),
                             "parameters": sum(p.numel() for p in module.parameters())})
            hooks.append(module.register_forward_hook(record))
    dummy = {"frames": torch.zeros(batch, 64, 64, dtype=torch.uint8), "states": torch.zeros(batch, STATE_DIM),
             "actions": torch.zeros(batch, 2), "next_states": torch.zeros(batch, STATE_DIM)}
    try:
        with torch.no_grad():
            model.losses(dummy)
    finally:
        for hook in hooks:
            hook.remove()
    table = pd.DataFrame(rows)
    total = sum(p.numel() for p in model.parameters())
    return pd.concat([table, pd.DataFrame([{"layer": "total", "type": "", "output shape": "", "parameters": total}])],
                     ignore_index=True)
