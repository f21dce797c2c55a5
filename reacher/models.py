"""Actor and critic of docs/design.md §3 (Lillicrap et al. 2015, whose structure the thesis reused).

Actor: state → 400 → 300 → action (ReLU; tanh out, or linear: ``Hyperparameters.actor_output``). Critic: state → 400, the action joins at the
300-unit layer, → 1. Hidden layers keep PyTorch's default initialisation, which is Lillicrap's
U(±1/√fan_in); the final layers are drawn from U(±3·10⁻³). Sizes come from
:class:`reacher.profiles.Hyperparameters`.
"""

from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

from reacher.profiles import CHOICES

FINAL_LAYER_INIT = 3e-3


def _final_layer(inputs: int, outputs: int) -> nn.Linear:
    layer = nn.Linear(inputs, outputs)
    nn.init.uniform_(layer.weight, -FINAL_LAYER_INIT, FINAL_LAYER_INIT)
    nn.init.uniform_(layer.bias, -FINAL_LAYER_INIT, FINAL_LAYER_INIT)
    return layer


class Actor(nn.Module):
    """μ(s): states (N, state_dim) → actions (N, action_dim), in [-1, 1] with ``output="tanh"``;
    with ``"linear"`` unbounded, and the environment clips them (keras-rl's Pendulum example)."""

    def __init__(self, state_dim: int, action_dim: int, hidden: Sequence[int] = (400, 300), output: str = "tanh") -> None:
        super().__init__()
        if output not in CHOICES["actor_output"]:
            raise ValueError(f"actor output={output!r}; expected one of {CHOICES['actor_output']}")
        self.squash = output == "tanh"
        layers: list[nn.Module] = []
        width = state_dim
        for units in hidden:
            layers += [nn.Linear(width, units), nn.ReLU()]
            width = units
        self.body = nn.Sequential(*layers)
        self.output = _final_layer(width, action_dim)

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        action = self.output(self.body(state))
        return torch.tanh(action) if self.squash else action


class Critic(nn.Module):
    """Q(s, a): the action joins after the first hidden layer. ``output`` is the final layer,
    whose weights carry the thesis' L2 penalty."""

    def __init__(self, state_dim: int, action_dim: int, hidden: Sequence[int] = (400, 300)) -> None:
        super().__init__()
        if len(hidden) != 2:
            raise ValueError(f"critic hidden={tuple(hidden)}; expected two sizes (state layer, joint layer)")
        self.state_layer = nn.Linear(state_dim, hidden[0])
        self.joint_layer = nn.Linear(hidden[0] + action_dim, hidden[1])
        self.output = _final_layer(hidden[1], 1)

    def forward(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        hidden = torch.relu(self.state_layer(state))
        hidden = torch.relu(self.joint_layer(torch.cat([hidden, action], dim=-1)))
        return self.output(hidden).squeeze(-1)


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """θ⁻ ← τθ + (1 − τ)θ⁻ for every parameter (one fused call)."""
    torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)
