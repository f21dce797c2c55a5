"""The pixel-only models of thesis 6.3, which learn a state from frames without any physical state.

- :class:`PixelAutoencoder`: the thesis' "full autoencoder": frame → conv encoder → ``latent``
  linear units (the RL state) → transposed-conv decoder → frame; loss: the reconstruction's MSE;
  with ``mean_removal`` (the thesis' setting) the memory's mean frame is subtracted before the
  encoder and added back after the decoder. Grey planar frames or colour Dart frames.
- :class:`VariationalAutoencoder`: the same encoder into two × ``latent`` units (the code's mean
  and log-variance), a sample of the code into the decoder; loss: the reconstruction's summed
  squared error per frame plus the code's KL divergence from N(0, I) (a Gaussian decoder of
  variance ½, β = 1). The RL state is the code's mean.
- :class:`PixelInverseModel`: two consecutive frames → the action between them; each frame
  passes the same encoder into ``latent`` linear units (the RL state), the two codes join in
  ``hidden`` ReLU units.
- :class:`PixelForwardModel`: frame and action → the next frame's code in a frozen, pretrained
  :class:`PixelAutoencoder` (its ``teacher``); the frame passes an encoder of its own into
  ``latent`` linear units (the RL state), the action joins there, then ``hidden`` ReLU units.

Sizes are :class:`~reacher.profiles.StateModelConfig`'s, as for thesis 6.2's models. Every model
has ``encode(frames)`` (the RL state, ``code_dim`` numbers) and ``losses(batch)``; none has
``predict_states``: the physical states are never their target. ``needs_next_frames`` says
whether a training batch must hold each frame's successor.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from reacher.profiles import StateModelConfig
from reacher.representations.models import ConvEncoder, FrameAutoencoder, as_input

PIXEL_MODEL_KINDS = ("pixel_autoencoder", "vae", "pixel_inverse", "pixel_forward")


class PixelAutoencoder(FrameAutoencoder):
    """A :class:`~reacher.representations.models.FrameAutoencoder` of grey or colour frames; MSE on
    pixels, no physical state."""

    kind = "pixel_autoencoder"

    def __init__(self, config: StateModelConfig = StateModelConfig(), mean_removal: bool = True,
                 mean_frame: Any = None, channels: int = 1) -> None:
        super().__init__(config, mean_removal, mean_frame, channels)

    def build_kwargs(self) -> dict[str, Any]:
        return {"mean_removal": self.mean_removal, "channels": self.channels}

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {"reconstruction": self.code_and_reconstruction_error(batch["frames"])[1]}


class VariationalAutoencoder(PixelAutoencoder):
    """A :class:`PixelAutoencoder` whose code is a Gaussian: mean and log-variance of ``latent``
    units each; the decoder reads a sample in training and the mean otherwise."""

    kind = "vae"

    def __init__(self, config: StateModelConfig = StateModelConfig(), mean_removal: bool = True,
                 mean_frame: Any = None, channels: int = 1) -> None:
        super().__init__(config, mean_removal, mean_frame, channels)
        self.to_log_variance = nn.Linear(self.encoder.features, config.latent)

    def posterior(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(centred frames, the code's mean, its log-variance)."""
        centred = self.centred(frames)
        features = self.encoder(centred)
        return centred, self.to_code(features), self.to_log_variance(features)

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        centred, mean, log_variance = self.posterior(batch["frames"])
        code = mean + torch.randn_like(mean) * torch.exp(0.5 * log_variance)  # the reparameterisation
        squared = (self.decoder(code) - centred).pow(2).flatten(1).sum(1)
        kl = 0.5 * (mean.pow(2) + log_variance.exp() - 1.0 - log_variance).sum(1)
        return {"reconstruction": squared.mean(), "kl": kl.mean()}

    @torch.no_grad()
    def kl_per_unit(self, frames: torch.Tensor) -> torch.Tensor:
        """Each code unit's mean KL divergence on ``frames``: a unit near 0 carries nothing (collapsed)."""
        _, mean, log_variance = self.posterior(frames)
        return (0.5 * (mean.pow(2) + log_variance.exp() - 1.0 - log_variance)).mean(0)


class PixelInverseModel(nn.Module):
    """(frame, next frame) → the action between them; each frame's ``latent`` linear code is the RL state."""

    kind = "pixel_inverse"
    needs_next_frames = True

    def __init__(self, config: StateModelConfig = StateModelConfig(), channels: int = 1) -> None:
        super().__init__()
        self.config, self.channels = config, channels
        self.encoder = ConvEncoder(config, channels=channels)
        self.to_code = nn.Linear(self.encoder.features, config.latent)
        self.head = nn.Sequential(nn.Linear(2 * config.latent, config.hidden), nn.ReLU(),
                                  nn.Linear(config.hidden, 2), nn.Tanh())
        self.code_dim = config.latent

    def build_kwargs(self) -> dict[str, Any]:
        return {"channels": self.channels}

    def encode(self, frames: torch.Tensor) -> torch.Tensor:
        return self.to_code(self.encoder(as_input(frames)))

    def predict_actions(self, frames: torch.Tensor, next_frames: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([self.encode(frames), self.encode(next_frames)], dim=-1))

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {"action": torch.mean(
            (self.predict_actions(batch["frames"], batch["next_frames"]) - batch["actions"]) ** 2)}


class PixelForwardModel(nn.Module):
    """(frame, action) → the next frame's code in the frozen ``teacher`` autoencoder; the frame's
    own ``latent`` linear code is the RL state."""

    kind = "pixel_forward"
    needs_next_frames = True

    def __init__(self, teacher: PixelAutoencoder, config: StateModelConfig = StateModelConfig()) -> None:
        super().__init__()
        self.config, self.channels = config, teacher.channels
        self.teacher = teacher.eval().requires_grad_(False)
        self.encoder = ConvEncoder(config, channels=self.channels)
        self.to_code = nn.Linear(self.encoder.features, config.latent)
        self.head = nn.Sequential(nn.Linear(config.latent + 2, config.hidden), nn.ReLU(),
                                  nn.Linear(config.hidden, teacher.code_dim))
        self.code_dim = config.latent

    def build_kwargs(self) -> dict[str, Any]:
        return {"teacher": {"kind": self.teacher.kind, "config": self.teacher.config, **self.teacher.build_kwargs()}}

    def train(self, mode: bool = True) -> PixelForwardModel:
        super().train(mode)
        self.teacher.eval()  # frozen: its code is the target, whatever mode the model is in
        return self

    def encode(self, frames: torch.Tensor) -> torch.Tensor:
        return self.to_code(self.encoder(as_input(frames)))

    def predict_next_codes(self, frames: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([self.encode(frames), actions], dim=-1))

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        with torch.no_grad():
            target = self.teacher.encode(batch["next_frames"])
        return {"next_code": torch.mean((self.predict_next_codes(batch["frames"], batch["actions"]) - target) ** 2)}
