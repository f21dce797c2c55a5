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
:mod:`reacher.representations.building` builds, saves and loads them.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import nn

from reacher.learning.networks import conv_stack, scaled_frames
from reacher.profiles import StateModelConfig

MODEL_KINDS = ("internal", "autoencoder", "forward")
STATE_DIM = 4


def as_input(frames: torch.Tensor) -> torch.Tensor:
    """uint8 frames (N, H, W) or (N, H, W, C) → float (N, C, H, W) in [0, 1] (C = 1 for (N, H, W))."""
    if frames.dim() == 3:
        frames = frames.unsqueeze(-1)
    if frames.dim() != 4 or frames.shape[-1] not in (1, 3):
        raise ValueError(f"frames of shape {tuple(frames.shape)}; expected (N, H, W), (N, H, W, 1) or (N, H, W, 3)")
    return scaled_frames(frames)


class ConvEncoder(nn.Module):
    """Convolutions (ReLU, stride 2, 'same' padding) and a flatten: (N, C, S, S) → (N, features)."""

    def __init__(self, config: StateModelConfig, image_size: int = 64, channels: int = 1) -> None:
        super().__init__()
        self.net, self.output_shape = conv_stack(
            channels, image_size, [(filters, config.kernel_size, config.stride) for filters in config.conv_filters])
        self.features = math.prod(self.output_shape)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class ConvDecoder(nn.Module):
    """The encoder mirrored: (N, code) → fully connected → transposed convolutions → (N, C, S, S), linear."""

    def __init__(self, config: StateModelConfig, encoder: ConvEncoder, code: int, channels: int = 1) -> None:
        super().__init__()
        self.shape = encoder.output_shape
        self.input = nn.Sequential(nn.Linear(code, encoder.features), nn.ReLU())
        filters = list(config.conv_filters)
        layers: list[nn.Module] = []
        for i in reversed(range(len(filters))):
            outputs = filters[i - 1] if i > 0 else channels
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
    needs_next_frames = False

    def __init__(self, config: StateModelConfig = StateModelConfig()) -> None:
        super().__init__()
        self.config = config
        self.encoder = ConvEncoder(config)
        self.head = nn.Sequential(nn.Linear(self.encoder.features, config.hidden), nn.ReLU(),
                                  nn.Linear(config.hidden, STATE_DIM))
        self.code_dim = STATE_DIM

    def build_kwargs(self) -> dict[str, Any]:
        return {}

    def predict_states(self, frames: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(as_input(frames)))

    def encode(self, frames: torch.Tensor) -> torch.Tensor:
        return self.predict_states(frames)

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {"state": state_loss(self.predict_states(batch["frames"]), batch["states"])}


class FrameAutoencoder(nn.Module):
    """Frame → conv encoder → ``latent`` linear code (the RL state) → transposed-conv decoder →
    frame. With ``mean_removal`` the memory's mean frame is subtracted before the encoder and added
    back after the decoder. The core of 6.2's :class:`StateAutoencoder` and of 6.3's
    :class:`~reacher.representations.pixel_models.PixelAutoencoder`."""

    needs_next_frames = False

    def __init__(self, config: StateModelConfig, mean_removal: bool, mean_frame: Any = None, channels: int = 1) -> None:
        super().__init__()
        self.config, self.mean_removal, self.channels = config, mean_removal, channels
        self.encoder = ConvEncoder(config, channels=channels)
        self.to_code = nn.Linear(self.encoder.features, config.latent)
        self.decoder = ConvDecoder(config, self.encoder, config.latent, channels)
        self.register_buffer("mean_frame", mean_frame_buffer(mean_frame, channels))
        self.code_dim = config.latent

    def centred(self, frames: torch.Tensor) -> torch.Tensor:
        x = as_input(frames)
        return x - self.mean_frame if self.mean_removal else x

    def encode(self, frames: torch.Tensor) -> torch.Tensor:
        return self.to_code(self.encoder(self.centred(frames)))

    def reconstruct(self, frames: torch.Tensor) -> torch.Tensor:
        """The decoded frame on the [0, 1] scale, (N, C, S, S), the mean added back where it was removed."""
        decoded = self.decoder(self.encode(frames))
        return decoded + self.mean_frame if self.mean_removal else decoded

    def code_and_reconstruction_error(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The code of ``frames`` and the MSE of its decoding against the (centred) input."""
        centred = self.centred(frames)
        code = self.to_code(self.encoder(centred))
        return code, torch.mean((self.decoder(code) - centred) ** 2)


def mean_frame_buffer(mean_frame: Any, channels: int) -> torch.Tensor:
    """A memory's mean frame, (64, 64) or (64, 64, C), as (1, C, 64, 64) float; zeros where none is given."""
    if mean_frame is None:
        return torch.zeros(1, channels, 64, 64)
    mean = torch.as_tensor(mean_frame, dtype=torch.float32)
    return (mean.view(1, 1, 64, 64) if mean.dim() == 2 else mean.permute(2, 0, 1).reshape(1, channels, 64, 64)).clone()


class StateAutoencoder(FrameAutoencoder):
    """A :class:`FrameAutoencoder` of grey frames whose code also predicts the physical states
    linearly. Loss: reconstruction MSE + state loss."""

    kind = "autoencoder"

    def __init__(self, config: StateModelConfig = StateModelConfig(), mean_removal: bool = False,
                 mean_frame: Any = None) -> None:
        super().__init__(config, mean_removal, mean_frame)
        self.to_states = nn.Linear(config.latent, STATE_DIM)

    def build_kwargs(self) -> dict[str, Any]:
        return {"mean_removal": self.mean_removal}

    def predict_states(self, frames: torch.Tensor) -> torch.Tensor:
        return self.to_states(self.encode(frames))

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        code, reconstruction = self.code_and_reconstruction_error(batch["frames"])
        return {"reconstruction": reconstruction, "state": state_loss(self.to_states(code), batch["states"])}


class ForwardModel(nn.Module):
    """(frame, action) → next physical states. The frame passes the conv encoder and
    ``forward_code`` sigmoid units (the RL state); the action joins there, then ``hidden`` ReLU units."""

    kind = "forward"
    needs_next_frames = False

    def __init__(self, config: StateModelConfig = StateModelConfig()) -> None:
        super().__init__()
        self.config = config
        self.encoder = ConvEncoder(config)
        self.to_code = nn.Sequential(nn.Linear(self.encoder.features, config.forward_code), nn.Sigmoid())
        self.head = nn.Sequential(nn.Linear(config.forward_code + 2, config.hidden), nn.ReLU(),
                                  nn.Linear(config.hidden, STATE_DIM))
        self.code_dim = config.forward_code

    def build_kwargs(self) -> dict[str, Any]:
        return {}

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
