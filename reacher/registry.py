"""The Gymnasium ids of the package's environments, and the one way the package makes them.

Nothing registers on import: :func:`make_env` and :func:`make_vec_env` register first, so a fresh
worker process needs no import for its side effect; code that calls ``gymnasium.make`` itself calls
:func:`register_environments` once (idempotent).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

# id -> registration; entry points are strings so that making one imports only its own layer
ENVIRONMENTS: dict[str, dict[str, Any]] = {
    "reacher/PlanarReacher-v0": {"entry_point": "reacher.envs.planar:PlanarReacherEnv",
                                 "vector_entry_point": "reacher.envs.planar:PlanarReacherVecEnv"},
    # the same arm observed through its 64×64 grey frames only: thesis 6.3's end-to-end learning
    "reacher/PixelPlanarReacher-v0": {"entry_point": "reacher.envs.planar:PlanarReacherEnv",
                                      "vector_entry_point": "reacher.envs.planar:PlanarReacherVecEnv",
                                      "kwargs": {"observation": "pixels"}},
    "reacher/DartReacher-v0": {"entry_point": "reacher.envs.dart:DartReacherEnv"},
    # the planar arm seen through a pretrained state model of reacher.representations (thesis 6.2)
    "reacher/EncodedPlanarReacher-v0": {
        "entry_point": "reacher.representations.encoded:make_encoded_reacher",
        "vector_entry_point": "reacher.representations.encoded:make_encoded_reacher_vec"},
}


def register_environments() -> None:
    """Register every id of :data:`ENVIRONMENTS` with Gymnasium (idempotent)."""
    for env_id, registration in ENVIRONMENTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, **registration)


def make_env(env_id: str, max_episode_steps: int | None = None, **env_kwargs: Any) -> gym.Env:
    """``gymnasium.make`` after registering; ``max_episode_steps`` applies to the package's reachers
    (a foreign id such as ``Pendulum-v1`` keeps its own limit)."""
    register_environments()
    if max_episode_steps is not None and env_id in ENVIRONMENTS:
        return gym.make(env_id, max_episode_steps=max_episode_steps, **env_kwargs)
    return gym.make(env_id, **env_kwargs)


def make_vec_env(env_id: str, num_envs: int, **env_kwargs: Any) -> gym.vector.VectorEnv:
    """The id's own batched implementation (``vector_entry_point``), after registering."""
    register_environments()
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **env_kwargs)
