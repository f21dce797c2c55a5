"""Exploration noise: the Ornstein-Uhlenbeck process of keras-rl (and of Lillicrap et al.)."""

from __future__ import annotations

import math

import numpy as np

from reacher.profiles import CHOICES


class OrnsteinUhlenbeckNoise:
    """x ← x + θ(μ − x)dt + σ√dt·𝒩(0, 1), per action dimension.

    keras-rl's ``OrnsteinUhlenbeckProcess`` with the thesis' settings θ = 0.15, μ = 0,
    σ = 0.3, dt = 0.01. Its stationary standard deviation is σ/√(2θ) ≈ 0.55, reached only after
    about 1/(θ·dt) ≈ 667 steps. ``reset()`` returns x to μ (``reset="zero"``, as Lillicrap et al.
    and SB3) or draws it from 𝒩(μ, σ²) (``reset="random"``, keras-rl's ``reset_states``).
    """

    def __init__(self, size: int, theta: float = 0.15, sigma: float = 0.3, dt: float = 0.01, mu: float = 0.0,
                 rng: np.random.Generator | None = None, reset: str = "zero") -> None:
        if reset not in CHOICES["ou_reset"]:
            raise ValueError(f"OU reset={reset!r}; expected one of {CHOICES['ou_reset']}")
        self.size, self.theta, self.sigma, self.dt, self.mu, self.reset_mode = size, theta, sigma, dt, mu, reset
        self.rng = rng if rng is not None else np.random.default_rng()
        self.state = np.full(size, mu, dtype=np.float64)

    def reset(self) -> None:
        if self.reset_mode == "random":
            self.state[:] = self.rng.normal(self.mu, self.sigma, self.size)
        else:
            self.state[:] = self.mu

    def sample(self) -> np.ndarray:
        self.state += (self.theta * (self.mu - self.state) * self.dt
                       + self.sigma * math.sqrt(self.dt) * self.rng.standard_normal(self.size))
        return self.state.copy()


def performed_and_stored(action: np.ndarray, stored_action: str) -> tuple[np.ndarray, np.ndarray]:
    """An explored action μ(s) + noise as the arm performs it (clipped to [-1, 1]) and as the replay
    memory keeps it: clipped too, or as drawn (``Hyperparameters.stored_action``)."""
    clipped = np.clip(action, -1.0, 1.0)
    return clipped, (clipped if stored_action == "clipped" else action)
