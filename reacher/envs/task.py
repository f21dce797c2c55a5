"""The reaching task that both arms share: reward, action checks, angles and target sampling.

Written once for numpy arrays and torch tensors (through the array API), so that the single
environments, the batched one and the renderers use the same functions.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from array_api_compat import array_namespace

MAX_EPISODE_STEPS: int = 1000
OBSERVATIONS = ("state", "pixels", "both")


def array_module(array: Any) -> Any:
    """The array-API namespace of ``array``: numpy itself for numpy arrays and Python numbers
    (compliant since numpy 2.0, and without the wrapper's per-call cost on the hot path), else
    array_api_compat's wrapper (torch)."""
    return np if isinstance(array, np.ndarray | np.generic | float | int) else array_namespace(array)


def wrap_angle(angle: Any) -> Any:
    """Angles wrapped into [-π, π), for angles less than a turn outside it (one step never is).

    Two selects instead of a floating-point remainder: this runs on every step of every arm.
    """
    xp = array_module(angle)
    angle = xp.where(angle >= math.pi, angle - 2 * math.pi, angle)
    return xp.where(angle < -math.pi, angle + 2 * math.pi, angle)


def reach_reward(distance_before: Any, distance_after: Any, max_change: float) -> Any:
    """The thesis' r = r_dist · r_ctrl = exp(-d_new) · (d_old - d_new), normalised into [-1, 1].

    ``max_change`` bounds |d_old - d_new| over one step, so the result lies in [-1, 1].
    """
    xp = array_module(distance_after)
    return xp.exp(-distance_after) * (distance_before - distance_after) / max_change


def point_in_disk(rng: np.random.Generator, radius: float) -> tuple[float, float]:
    """A point uniform over the disk of ``radius`` around the origin (two draws from ``rng``)."""
    r = radius * math.sqrt(rng.uniform())
    direction = rng.uniform(-math.pi, math.pi)
    return r * math.cos(direction), r * math.sin(direction)


def check_action(action: Any, shape: tuple[int, ...]) -> None:
    """Raise ``ValueError`` unless ``action`` has ``shape`` and only finite numbers."""
    if tuple(action.shape) != shape:
        raise ValueError(f"action has shape {tuple(action.shape)}, expected {shape} (values in [-1, 1])")
    xp = array_module(action)
    if not bool(xp.all(xp.isfinite(action))):
        raise ValueError(f"action contains NaN or infinite values: {action!r}; expected finite values in [-1, 1]")


def check_options(observation: str, max_episode_steps: int, render_mode: str | None) -> None:
    """Raise ``ValueError`` for an unknown observation mode, step limit or render mode."""
    if observation not in OBSERVATIONS:
        raise ValueError(f"observation={observation!r}; expected one of {OBSERVATIONS}")
    if not (isinstance(max_episode_steps, int) and max_episode_steps > 0):
        raise ValueError(f"max_episode_steps={max_episode_steps!r}; expected a positive int")
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode={render_mode!r}; expected None or 'rgb_array'")
