"""The inverse model of thesis 6.1 (fig:modelExperimentAInverse, docs/design.md §4).

It learns which action moved the gripper where: input the arm's angles before an action and the
gripper's position after it, output the action. Its data are random actions from random starts;
at test time it is given the true target, mostly out of one step's reach, in place of the "next
gripper position", so it acts as a policy on the physical states (angles, target) themselves.

    data = collect_random_transitions("reacher/PlanarReacher-v0", episodes=1000, seed=0)
    model = train_inverse_model(data, batches=250_000, batch_size=1000, seed=0)
    evaluate_policy(InverseModelPolicy(model), episodes=100, seed=10_000)

**Chosen** where the figure is lost: two hidden layers of 100 tanh units, tanh output (actions lie
in [-1, 1]²), the angles entering as (sin, cos) of each, so that the wrap at ±π is no edge, Adam
with learning rate 1e-3, mean squared error on the action.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from reacher.device import resolve_device
from reacher.envs.kinematics import forward_kinematics
from reacher.registry import make_env, make_vec_env, register_environments

HIDDEN: tuple[int, ...] = (100, 100)
LEARNING_RATE: float = 1e-3


@dataclass
class Transitions:
    """Random-action experience: angles/π before each action (N, 2), gripper after it (N, 2), action (N, 2)."""

    angles: np.ndarray
    gripper: np.ndarray
    actions: np.ndarray

    def __len__(self) -> int:
        return len(self.actions)


class InverseModel(nn.Module):
    """(angles/π before, gripper position after) → action in [-1, 1]²."""

    def __init__(self, hidden: tuple[int, ...] = HIDDEN) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = 6  # sin and cos of two angles, the gripper's x and y
        for units in hidden:
            layers += [nn.Linear(width, units), nn.Tanh()]
            width = units
        layers += [nn.Linear(width, 2), nn.Tanh()]
        self.net = nn.Sequential(*layers)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        """``observation`` (..., 4): θ₁/π, θ₂/π, then the wanted gripper position (x, y)."""
        angles = observation[..., :2] * math.pi
        return self.net(torch.cat([torch.sin(angles), torch.cos(angles), observation[..., 2:]], dim=-1))


def collect_random_transitions(env_id: str, episodes: int, seed: int = 0, max_episode_steps: int = 1000,
                               **env_kwargs: Any) -> Transitions:
    """``episodes`` episodes of uniformly random actions from random starts, each up to
    ``max_episode_steps`` long (they end early where the random arm hits its target).

    The planar reacher runs all episodes at once in its batched form; others, like the Dart
    reacher, one after the other, reading the fingertip from the simulation.
    """
    if not (isinstance(episodes, int) and episodes > 0):
        raise ValueError(f"episodes={episodes!r}; expected a positive int")
    rng = np.random.default_rng(seed)
    angles, gripper, actions = [], [], []
    register_environments()
    if gym.spec(env_id).vector_entry_point is not None:
        envs = make_vec_env(env_id, episodes, max_episode_steps=max_episode_steps, **env_kwargs)
        observation, _ = envs.reset(seed=seed)
        alive = np.ones(episodes, dtype=bool)
        for _ in range(max_episode_steps):
            action = rng.uniform(-1.0, 1.0, size=(episodes, 2))
            following, _, terminated, truncated, info = envs.step(action)
            after = (np.where(((terminated | truncated))[:, None], info["final_obs"], following)
                     if "final_obs" in info else following)
            angles.append(observation[alive, :2])
            gripper.append(forward_kinematics(after[alive, :2].astype(np.float64) * math.pi)[1])
            actions.append(action[alive])
            alive &= ~(terminated | truncated)
            observation = following
            if not alive.any():
                break
        envs.close()
    else:
        env = make_env(env_id, max_episode_steps, **env_kwargs)
        for episode in range(episodes):
            observation, _ = env.reset(seed=seed + episode)
            for _ in range(max_episode_steps):
                action = rng.uniform(-1.0, 1.0, size=2)
                following, _, terminated, truncated, _ = env.step(action)
                angles.append(observation[None, :2])
                gripper.append(env.unwrapped.fingertip[None])
                actions.append(action[None])
                observation = following
                if terminated or truncated:
                    break
        env.close()
    return Transitions(np.concatenate(angles).astype(np.float32), np.concatenate(gripper).astype(np.float32),
                       np.concatenate(actions).astype(np.float32))


def train_inverse_model(data: Transitions, batches: int, batch_size: int = 1000, seed: int = 0,
                        device: str = "auto", progress: bool = True) -> InverseModel:
    """Fit an :class:`InverseModel` on ``batches`` minibatches drawn uniformly from ``data``."""
    if not (isinstance(batches, int) and batches > 0 and isinstance(batch_size, int) and batch_size > 0):
        raise ValueError(f"batches={batches!r}, batch_size={batch_size!r}; expected positive ints")
    device = resolve_device(device)
    torch.manual_seed(seed)
    generator = torch.Generator(device=device).manual_seed(seed)
    inputs = torch.as_tensor(np.concatenate([data.angles, data.gripper], axis=1), device=device)
    targets = torch.as_tensor(data.actions, device=device)
    model = InverseModel().to(device)
    optimizer = torch.optim.Adam(model.parameters(), lr=LEARNING_RATE)
    bar = tqdm(range(batches), desc="inverse model", unit="batch", disable=not progress, mininterval=1.0)
    for _ in bar:
        index = torch.randint(len(targets), (batch_size,), device=device, generator=generator)
        loss = torch.nn.functional.mse_loss(model(inputs[index]), targets[index])
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
    bar.close()
    return model.cpu().eval()


class InverseModelPolicy:
    """The inverse model as a policy: the observation (angles, target) is its input, the target
    standing in for the next gripper position."""

    def __init__(self, model: InverseModel) -> None:
        self.model = model.eval()

    @torch.no_grad()
    def __call__(self, observation: Any) -> np.ndarray:
        return self.model(torch.as_tensor(np.asarray(observation), dtype=torch.float32)).numpy()
