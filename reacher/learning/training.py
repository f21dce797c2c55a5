"""Training entry point, learning records and the test of a trained actor.

    result = train("ddpg", "reacher/PlanarReacher-v0", steps=200_000, seed=0, device="auto",
                   checkpoint="runs/ddpg-0.pt")
    success_rate(result.actor, "reacher/PlanarReacher-v0", episodes=100)

A training that is interrupted (Ctrl-C, a killed process) resumes from its checkpoint when it is
started again with the same checkpoint path; one that finished returns its result at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from torch import nn

from reacher.device import resolve_device
from reacher.learning.episodes import RECORD_COLUMNS
from reacher.learning.evaluation import Evaluation, evaluate_policy
from reacher.learning.networks import to_action_space
from reacher.profiles import Hyperparameters, get_hyperparameters
from reacher.registry import make_env



@dataclass
class TrainingResult:
    """What :func:`train` returns."""

    algorithm: str
    actor: nn.Module
    critic: nn.Module
    record: pd.DataFrame
    hyperparameters: Hyperparameters
    steps: int
    seed: int
    wall_time: float
    """Seconds of training up to its last step, a resumed run's earlier attempts included."""


class ActorPolicy:
    """The deterministic policy μ(s) of a trained actor, for :func:`evaluate_policy`; its outputs,
    clipped to [-1, 1] (a linear actor's are unbounded), are scaled onto ``[low, high]`` of the
    environment's actions."""

    def __init__(self, actor: nn.Module, device: torch.device | str = "cpu", low: Any = -1.0, high: Any = 1.0) -> None:
        self.device = torch.device(device)
        self.actor = actor.to(self.device).eval()
        self.low, self.high = np.asarray(low, dtype=np.float32), np.asarray(high, dtype=np.float32)

    @torch.no_grad()
    def __call__(self, observation: Any) -> np.ndarray:
        state = torch.as_tensor(np.asarray(observation), dtype=torch.float32, device=self.device)
        action = self.actor(state).clamp(-1.0, 1.0).cpu().numpy()
        return to_action_space(action, self.low, self.high)


def evaluate_actor(actor: nn.Module, env_id: str = "reacher/PlanarReacher-v0", episodes: int = 100, seed: int = 10_000,
                   device: str = "cpu", **env_kwargs: Any) -> Evaluation:
    """Success and length of each of ``episodes`` test episodes of the deterministic policy."""
    space = make_env(env_id, **env_kwargs).action_space
    return evaluate_policy(ActorPolicy(actor, device, space.low, space.high), env_id, episodes=episodes, seed=seed,
                           **env_kwargs)


def success_rate(actor: nn.Module, env_id: str = "reacher/PlanarReacher-v0", episodes: int = 100, seed: int = 10_000,
                 **env_kwargs: Any) -> float:
    """Share of ``episodes`` test episodes that the deterministic policy finishes successfully."""
    return evaluate_actor(actor, env_id, episodes, seed, **env_kwargs).success_rate


def train(algorithm: str, env_id: str = "reacher/PlanarReacher-v0", steps: int = 100_000, seed: int = 0,
          device: str = "auto", checkpoint: str | Path | None = None, progress: bool = True,
          env_kwargs: dict | None = None, checkpoint_every: float = 30.0, **overrides: Any) -> TrainingResult:
    """Train ``algorithm`` (``"ddpg"``, ``"distributed_ddpg"`` or ``"async_ddpg"``) for ``steps``
    environment steps (all workers together) and return the actor and its learning record.

    ``overrides`` replace single hyperparameters (:class:`reacher.profiles.Hyperparameters`).
    With ``checkpoint``, the state is saved there every ``checkpoint_every`` seconds (between
    episodes for the baseline) and at the end; a later call with the same path goes on from it.
    """
    from reacher.learning.algorithms import ALGORITHMS

    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; expected one of {sorted(ALGORITHMS)}")
    if not (isinstance(steps, int) and steps > 0):
        raise ValueError(f"steps={steps!r}; expected a positive int")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        raise ValueError(f"seed={seed!r}; expected an int ≥ 0 (it seeds numpy's and torch's generators)")
    hyperparameters = get_hyperparameters(**overrides)
    cls = ALGORITHMS[algorithm]
    # "auto" means CUDA where the algorithm can use it: the baseline, and the parallel variants in
    # the lockstep schedule; their worker processes update shared CPU memory, as the thesis' ran on CPUs
    resolved = resolve_device("cpu" if device == "auto" and "cuda" not in cls.devices_for(hyperparameters) else device)
    agent = cls(env_id, hyperparameters, seed=seed, device=resolved, env_kwargs=env_kwargs or {})
    record = agent.learn(steps, checkpoint=Path(checkpoint) if checkpoint else None, progress=progress,
                         checkpoint_every=checkpoint_every)
    frame = pd.DataFrame(record, columns=RECORD_COLUMNS)
    # the agent's clock, not the last finished episode's: the episodes that the last step cuts short count too
    return TrainingResult(algorithm, agent.actor_cpu(), agent.critic_cpu(), frame, hyperparameters, steps, seed,
                          agent.wall_time)
