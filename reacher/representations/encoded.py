"""The planar reacher as the DDPG sees it in thesis 6.2: pixels in, a frozen state model's output out.

``gymnasium.make("reacher/EncodedPlanarReacher-v0", model="…/model.pt", background_noise=True)``
is a :class:`~reacher.envs.planar.PlanarReacherEnv` that observes pixels only
(``observation="pixels"``), wrapped in :class:`StateModelObservation`: each 64×64 frame goes
through the model's ``encode`` in torch, once per step and without gradients, and the DDPG learns
and is tested on the result. Neither reads the physical states: the wrapped environment has none
in its observations.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from torch import nn

from reacher.envs.planar import PlanarReacherEnv, PlanarReacherVecEnv
from reacher.envs.task import MAX_EPISODE_STEPS
from reacher.representations.building import load_state_model


class StateModelObservation(gym.ObservationWrapper):
    """Observations = ``model.encode(frame)`` as float32 vectors of ``model.code_dim`` numbers.

    :param env: an environment whose observations are uint8 frames (64, 64, 1)
    :param model: a state model of :mod:`reacher.representations.models` (frozen here)
    :param device: where the model runs
    """

    def __init__(self, env: gym.Env, model: nn.Module, device: str | torch.device = "cpu") -> None:
        super().__init__(env)
        space = env.observation_space
        if not (isinstance(space, spaces.Box) and space.dtype == np.uint8 and space.shape[:2] == (64, 64)):
            raise ValueError(f"StateModelObservation needs an environment that observes 64×64 uint8 frames; "
                             f"got observation space {space}")
        self.device = torch.device(device)
        self.model = model.to(self.device).eval().requires_grad_(False)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(model.code_dim,), dtype=np.float32)

    @torch.no_grad()
    def observation(self, observation: np.ndarray) -> np.ndarray:
        frame = torch.from_numpy(np.ascontiguousarray(observation)).to(self.device).unsqueeze(0)
        return self.model.encode(frame)[0].cpu().numpy()


class StateModelVecObservation(gym.vector.VectorWrapper):
    """:class:`StateModelObservation` for a batch: every sub-environment's frame encoded in one call,
    ``info["final_obs"]`` (the last frames of the episodes that ended, which a learner stores as
    their s') too. Gymnasium's ``VectorObservationWrapper`` refuses the batched reacher's same-step
    autoreset, hence ours. Its state (for a checkpoint) is the arms'."""

    def __init__(self, env: gym.vector.VectorEnv, model: nn.Module, device: str | torch.device = "cpu") -> None:
        super().__init__(env)
        self.device = torch.device(device)
        self.model = model.to(self.device).eval().requires_grad_(False)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(model.code_dim,), dtype=np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, env.num_envs)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict]:
        observations, info = self.env.reset(**kwargs)
        return self.observations(observations), info

    def step(self, actions: Any) -> tuple[np.ndarray, Any, Any, Any, dict]:
        observations, rewards, terminated, truncated, info = self.env.step(actions)
        codes = self.observations(observations)
        if "final_obs" in info:  # only the ended rows were reset: the others' last frames are their observations
            ended = np.asarray(info["_final_obs"], dtype=bool)
            final = codes.copy()
            final[ended] = self.observations(info["final_obs"][ended])
            info = {**info, "final_obs": final}
        return codes, rewards, terminated, truncated, info

    def state_dict(self) -> dict[str, Any]:
        return self.env.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.env.load_state_dict(state)

    @torch.no_grad()
    def observations(self, observations: np.ndarray) -> np.ndarray:
        return self.model.encode(torch.from_numpy(np.ascontiguousarray(observations)).to(self.device)).cpu().numpy()


@lru_cache(maxsize=8)
def _cached_model(path: str, device: str) -> nn.Module:
    # a test or a training makes many environments from one model file: read it once per process
    return load_state_model(path, device)


def make_encoded_reacher(model: str | Path, background_noise: bool = False, device: str = "cpu",
                         max_episode_steps: int = MAX_EPISODE_STEPS, render_mode: str | None = None,
                         **env_kwargs: Any) -> StateModelObservation:
    """The entry point of ``reacher/EncodedPlanarReacher-v0``: a pixel-only planar reacher observed
    through the state model saved at ``model`` (:func:`~reacher.representations.models.save_state_model`)."""
    env = PlanarReacherEnv(observation="pixels", background_noise=background_noise, render_mode=render_mode,
                           max_episode_steps=max_episode_steps, **env_kwargs)
    return StateModelObservation(env, _cached_model(str(Path(model).resolve()), str(device)), device)


def make_encoded_reacher_vec(num_envs: int, model: str | Path, background_noise: bool = False, device: str = "cpu",
                             max_episode_steps: int = MAX_EPISODE_STEPS, **env_kwargs: Any) -> StateModelVecObservation:
    """The vector entry point of ``reacher/EncodedPlanarReacher-v0``: sub-environment ``i`` seeded
    ``seed + i`` plays the same episodes as the physical-state reacher's, so tests compare alike."""
    env = PlanarReacherVecEnv(num_envs, observation="pixels", background_noise=background_noise,
                              max_episode_steps=max_episode_steps, **env_kwargs)
    return StateModelVecObservation(env, _cached_model(str(Path(model).resolve()), str(device)), device)
