"""What a trained actor and critic do beyond their test score, on the planar reacher, whatever
they observe: its physical states, its frames, or a state model's codes of its frames.

Three measurements explain a policy that spins the arm (a corner of the action square) or stands
on any other constant action:

- :func:`actor_saturation`: how many probe states the actor maps into one corner, and how far
  its output layer is driven (its pre-activation; tanh′ < 1e-4 beyond |5|).
- :func:`action_spread`: how much its actions differ across the probe states; ≈ 0 is a constant
  action, whichever it is.
- :func:`critic_sign_agreement`: how often the sign of the critic's ∂Q/∂a at a = μ(s) equals
  that of the one-step reward's ∂r/∂a, computed from the arm's kinematics. The one-step reward
  is the greedy part of Q; a critic that has learnt which way each joint should turn agrees
  far above the 50 % of a critic that has not.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from reacher.envs.kinematics import MAX_DISTANCE_CHANGE, STEP_ANGLE, gripper_distance, sample_starts, state_observation
from reacher.envs.task import reach_reward

SATURATED: float = 0.99
"""|μ(s)ᵢ| from which an action component counts as saturated."""
CORNER_SHARE: float = 0.9
"""A run *ends at a corner* when its actor maps at least this share of the probe states to one
saturated corner of the action square."""
CONSTANT_SPREAD: float = 0.02
"""A run *acts as a constant* when the standard deviation of each action component across the
probe states is below this (a hundredth of the action range): the arm then does the same thing
whatever it sees. A learnt reaching policy spreads its actions over most of [-1, 1] (the state
baseline at 1.6 M steps: 0.6–0.9)."""


PROBE_STATES: int = 2000
"""Probe states a run is diagnosed on unless its protocol names another count (smoke's runs do)."""


def probe_states(count: int = PROBE_STATES, seed: int = 123) -> torch.Tensor:
    """``count`` planar states drawn like episode starts (angles uniform, target in the disk)."""
    angles, target = sample_starts([np.random.default_rng([seed, i]) for i in range(count)])
    return torch.as_tensor(state_observation(angles, target))


def probe_frames(states: torch.Tensor, background_noise: bool = False) -> torch.Tensor:
    """The 64×64 grey frames (N, 64, 64, 1) uint8 that the planar reacher shows in ``states``."""
    from reacher.envs.planar_rendering import FastRenderer  # only where frames are diagnosed

    angles, target = states[:, :2].double().numpy() * np.pi, states[:, 2:].double().numpy()
    return torch.from_numpy(np.ascontiguousarray(
        FastRenderer(background_noise=background_noise).render(angles, target)))[..., None]


@torch.no_grad()
def action_spread(actor: nn.Module, observations: torch.Tensor) -> dict[str, Any]:
    """The mean action over the probe observations, each component's standard deviation across
    them, the larger of the two (the spread), and whether that makes a constant policy
    (:data:`CONSTANT_SPREAD`: both components nearly the same whatever the actor sees)."""
    actions = actor(observations).clamp(-1.0, 1.0)
    deviations = actions.std(dim=0)
    spread = float(deviations.max())
    return {"mean_action": [round(float(a), 4) for a in actions.mean(dim=0)],
            "action_sd": [round(float(d), 4) for d in deviations], "action_spread": spread,
            "constant": spread < CONSTANT_SPREAD}


@torch.no_grad()
def actor_saturation(actor: nn.Module, states: torch.Tensor) -> dict[str, Any]:
    """Share of states with both components saturated, the most common saturated corner and its
    share of all states, whether that makes a corner policy, and the mean |pre-activation|."""
    preactivation = actor.preactivation(states)
    actions = actor(states).clamp(-1.0, 1.0)
    saturated = (actions.abs() >= SATURATED).all(dim=1)
    corners, counts = torch.unique(torch.sign(actions[saturated]), dim=0, return_counts=True)
    top = int(counts.argmax()) if len(counts) else None
    corner_share = float(counts[top]) / len(states) if top is not None else 0.0
    return {"saturated_share": float(saturated.float().mean()),
            "corner": corners[top].tolist() if top is not None else None,
            "corner_share": corner_share,
            "at_corner": corner_share >= CORNER_SHARE,
            "mean_abs_preactivation": float(preactivation.abs().mean())}


def reward_gradient(states: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """∂r/∂a of the planar reacher's one-step reward at (s, a), a clipped to [-1, 1]."""
    angles, target = states[:, :2].double() * torch.pi, states[:, 2:].double()
    actions = actions.detach().double().clamp(-1.0, 1.0).requires_grad_(True)
    reward = reach_reward(gripper_distance(angles, target), gripper_distance(angles + actions * STEP_ANGLE, target),
                          MAX_DISTANCE_CHANGE)
    (gradient,) = torch.autograd.grad(reward.sum(), actions)
    return gradient.float()


def critic_sign_agreement(critic: nn.Module, actor: nn.Module, states: torch.Tensor,
                          observations: torch.Tensor | None = None) -> float:
    """Share of (state, joint) pairs where sign ∂Q/∂a = sign ∂r/∂a at a = clip(μ(s)); actor and
    critic see ``observations`` of the ``states`` (the states themselves by default)."""
    observations = states if observations is None else observations
    with torch.no_grad():
        actions = actor(observations).clamp(-1.0, 1.0)
    actions.requires_grad_(True)
    (critic_gradient,) = torch.autograd.grad(critic(observations, actions).sum(), actions)
    return float((torch.sign(critic_gradient) == torch.sign(reward_gradient(states, actions))).float().mean())


def policy_diagnostics(actor: nn.Module, critic: nn.Module, states: torch.Tensor | None = None,
                       observations: torch.Tensor | None = None) -> dict[str, Any]:
    """:func:`actor_saturation`, :func:`action_spread` and :func:`critic_sign_agreement` on the
    same probe states, seen as ``observations`` (rendered frames, or a state model's codes of
    them; the states themselves by default)."""
    states = probe_states() if states is None else states
    observations = states if observations is None else observations
    return {**actor_saturation(actor, observations), **action_spread(actor, observations),
            "sign_agreement": critic_sign_agreement(critic, actor, states, observations)}
