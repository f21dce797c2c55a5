"""The planar arm's geometry (thesis 5.1.1): link lengths, the step angle, the success distance,
forward kinematics and the start distribution, shared by the environments and the renderers.

Written once for numpy arrays and torch tensors through the array API (:mod:`reacher.envs.task`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from reacher.envs.task import array_module, point_in_disk

LINK_LENGTHS: tuple[float, float] = (0.45, 0.45)
REACH: float = sum(LINK_LENGTHS)
STEP_ANGLE: float = math.radians(2.0)
"""Rotation of a joint for an action component of 1."""
SUCCESS_DISTANCE: float = 0.1
MAX_DISTANCE_CHANGE: float = (LINK_LENGTHS[0] + 2 * LINK_LENGTHS[1]) * STEP_ANGLE
"""Bound on |d_old - d_new| in one step: the gripper moves at most (l1 + l2)·2° through the
shoulder plus l2·2° through the elbow, and d changes by no more than the gripper moves."""
IMAGE_SIZE: int = 64


def _gripper_xy(angles: Any) -> tuple[Any, Any, Any, Any]:
    """(elbow x, elbow y, gripper x, gripper y) for joint angles (..., 2)."""
    xp = array_module(angles)
    shoulder, total = angles[..., 0], angles[..., 0] + angles[..., 1]
    elbow_x, elbow_y = LINK_LENGTHS[0] * xp.cos(shoulder), LINK_LENGTHS[0] * xp.sin(shoulder)
    return elbow_x, elbow_y, elbow_x + LINK_LENGTHS[1] * xp.cos(total), elbow_y + LINK_LENGTHS[1] * xp.sin(total)


def forward_kinematics(angles: Any) -> tuple[Any, Any]:
    """Elbow and gripper positions (..., 2) for joint angles (..., 2): shoulder absolute, elbow relative."""
    xp = array_module(angles)
    elbow_x, elbow_y, gripper_x, gripper_y = _gripper_xy(angles)
    return xp.stack([elbow_x, elbow_y], axis=-1), xp.stack([gripper_x, gripper_y], axis=-1)


def gripper_distance(angles: Any, target: Any) -> Any:
    """Euclidean distance between gripper and target."""
    xp = array_module(angles)
    _, _, gripper_x, gripper_y = _gripper_xy(angles)
    dx, dy = gripper_x - target[..., 0], gripper_y - target[..., 1]
    return xp.sqrt(dx * dx + dy * dy)  # not ** 2: numpy scalars would go through pow()


def state_observation(angles: Any, target: Any) -> Any:
    """The 4 physical states (..., 4) float32: θ_shoulder/π, θ_elbow/π, target x, target y."""
    xp = array_module(angles)
    kwargs = {} if xp is np else {"device": angles.device}
    observation = xp.empty(angles.shape[:-1] + (4,), dtype=xp.float32, **kwargs)
    observation[..., :2] = angles * (1.0 / math.pi)
    observation[..., 2:] = target
    return observation


def sample_starts(rngs: list[np.random.Generator]) -> tuple[np.ndarray, np.ndarray]:
    """Start angles uniform in [-π, π)² and a target uniform over the reachable disk, one per generator.

    Each generator draws the angles, then targets until one lies outside the success distance, so
    its sequence of draws is the same whether it is sampled alone or in a batch.
    """
    angles = np.array([rng.uniform(-math.pi, math.pi, size=2) for rng in rngs]).reshape(-1, 2)
    target = np.empty_like(angles)
    pending = np.arange(len(rngs))
    while len(pending):
        target[pending] = [point_in_disk(rngs[i], REACH) for i in pending]
        pending = pending[gripper_distance(angles[pending], target[pending]) < SUCCESS_DISTANCE]
    return angles, target
