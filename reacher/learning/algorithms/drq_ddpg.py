"""The DDPG baseline with random-shift image augmentation (Kostrikov et al. 2020, DrQ; Yarats et al.
2021, DrQ-v2): beyond the thesis, today's simplest pixel trick beside its 2017 end-to-end result.

Every minibatch's frames s and s' are each padded by 4 pixels (their edge repeated) and cropped
back to 64×64 at a random offset, independently per frame; the update is the baseline's
otherwise. Acting and testing see the frames as they are.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from reacher.learning.algorithms.ddpg import DDPG

PAD = 4
"""Pixels of padding: DrQ's 4 (for 84×84 frames; we keep it for 64×64)."""


def random_shift(frames: torch.Tensor, generator: torch.Generator, pad: int = PAD) -> torch.Tensor:
    """Frames (N, H, W, C) on the 0–255 scale, each shifted by up to ``pad`` pixels in x and y
    (edge pixels repeated into the gap): float (N, H, W, C)."""
    n, h, w, c = frames.shape
    padded = F.pad(frames.permute(0, 3, 1, 2).to(torch.float32), (pad, pad, pad, pad), mode="replicate")
    dy = torch.randint(0, 2 * pad + 1, (n,), generator=generator, device=frames.device).tolist()
    dx = torch.randint(0, 2 * pad + 1, (n,), generator=generator, device=frames.device).tolist()
    # one slice per frame: a twentieth of the cost of one gather by advanced indexing on the CPU
    crops = [padded[i, :, y:y + h, x:x + w] for i, (y, x) in enumerate(zip(dy, dx))]
    return torch.stack(crops).permute(0, 2, 3, 1)


class DrQDDPG(DDPG):
    """:class:`DDPG` on frames whose every update sees randomly shifted s and s'."""

    in_thesis = False
    frames_only = True

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if not hasattr(self.memory, "frames"):
            raise ValueError(f"drq_ddpg augments frames; the environment observes {self.env.observation_space}")

    def update(self, states, actions, rewards, next_states, terminals) -> tuple[torch.Tensor, torch.Tensor]:
        return super().update(random_shift(states, self.generator), actions, rewards,
                              random_shift(next_states, self.generator), terminals)
