"""Reference policies for the reacher: what a learned policy must beat, and the upper bound.

- :class:`RandomPolicy`: uniformly random actions (the thesis compares its pixel results to it).
- :class:`ConstantPolicy`: one fixed action; spinning the joints sweeps the workspace, so the best
  constant action (:func:`best_constant_action`) reaches most targets within 1000 steps. Success
  within the step limit alone therefore flatters any policy; the mean steps tell them apart.
- :class:`JacobianPolicy`: the analytic controller, damped least squares on the arm's Jacobian,
  saturated at the 2° step: the upper bound of what a policy can do on this task.

Policies map a batch of state observations (N, 4) to actions (N, 2), both numpy arrays.
"""

from __future__ import annotations

import math

import numpy as np

from reacher.envs.kinematics import LINK_LENGTHS, STEP_ANGLE


class RandomPolicy:
    """Uniform actions in [-1, 1]² from a seeded generator."""

    def __init__(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, size=(len(observation), 2)).astype(np.float32)


class ConstantPolicy:
    """The same action in every state; ``action`` is (2,) or one action per environment (N, 2)."""

    def __init__(self, action: np.ndarray) -> None:
        self.action = np.asarray(action, dtype=np.float32)

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.action, (len(observation), 2))


class JacobianPolicy:
    """Δθ = Jᵀ(JJᵀ + λ²I)⁻¹ (target − gripper), scaled into [-1, 1]² keeping its direction.

    Reads the planar reacher's state observation (θ/π and the target). ``damping`` (λ) keeps the
    step bounded near the singular, stretched-out arm.
    """

    def __init__(self, damping: float = 0.05) -> None:
        self.damping = damping

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        observation = np.asarray(observation, dtype=np.float64)
        shoulder, elbow = observation[:, 0] * math.pi, observation[:, 1] * math.pi
        target = observation[:, 2:4]
        (l1, l2), total = LINK_LENGTHS, shoulder + elbow
        gripper = np.stack([l1 * np.cos(shoulder) + l2 * np.cos(total), l1 * np.sin(shoulder) + l2 * np.sin(total)], -1)
        error = target - gripper
        # J = [[a, b], [c, d]]: derivative of the gripper position by (shoulder, elbow)
        a, b = -l1 * np.sin(shoulder) - l2 * np.sin(total), -l2 * np.sin(total)
        c, d = l1 * np.cos(shoulder) + l2 * np.cos(total), l2 * np.cos(total)
        lam2 = self.damping**2
        # M = JJᵀ + λ²I, symmetric 2×2; solve M y = error, then Δθ = Jᵀ y
        m11, m12, m22 = a * a + b * b + lam2, a * c + b * d, c * c + d * d + lam2
        det = m11 * m22 - m12 * m12
        y1 = (m22 * error[:, 0] - m12 * error[:, 1]) / det
        y2 = (m11 * error[:, 1] - m12 * error[:, 0]) / det
        delta = np.stack([a * y1 + c * y2, b * y1 + d * y2], -1) / STEP_ANGLE
        scale = np.maximum(1.0, np.abs(delta).max(axis=1, keepdims=True))
        return (delta / scale).astype(np.float32)
