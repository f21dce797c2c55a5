"""reacher: Lötzsch (2017), deep RL for the continuous control of a robotic arm, reproduced.

The layers, bottom up: ``profiles``, ``paths``, ``device`` (configuration); ``envs`` (the arms and
their renderers); ``registry`` (their Gymnasium ids); ``simulation`` (environments in processes and
over TCP); ``learning`` (networks, DDPG and its variants, evaluation); ``representations`` (state
models of 6.2); ``experiments`` (the catalogue and its runner); ``reporting`` (tables, figures,
notebooks). Each imports only from the layers below it. Importing the package imports nothing: the
names below load on first use, and environments register where they are made
(:mod:`reacher.registry`).
"""

from __future__ import annotations

import importlib
from typing import Any

_PUBLIC = {"PlanarReacherEnv": "reacher.envs.planar", "PlanarReacherVecEnv": "reacher.envs.planar",
           "DartReacherEnv": "reacher.envs.dart", "AsyncEnvironment": "reacher.simulation.async_environment",
           "RemoteEnv": "reacher.simulation.remote", "register_environments": "reacher.registry",
           "make_env": "reacher.registry"}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'reacher' has no attribute {name!r}")
