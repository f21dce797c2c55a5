"""Exploration noise: the Ornstein-Uhlenbeck process of keras-rl (and of Lillicrap et al.)."""

from __future__ import annotations

import math

import numpy as np


class OrnsteinUhlenbeckNoise:
    """x ← x + θ(μ − x)dt + σ√dt·𝒩(0, 1), per action dimension; ``reset()`` returns x to μ.

    keras-rl's ``OrnsteinUhlenbeckProcess`` with the thesis' settings θ = 0.15, μ = 0,
    σ = 0.3, dt = 0.01. Its stationary standard deviation is σ/√(2θ) ≈ 0.55.
    """

    def __init__(self, size: int, theta: float = 0.15, sigma: float = 0.3, dt: float = 0.01, mu: float = 0.0,
                 rng: np.random.Generator | None = None) -> None:
        self.size, self.theta, self.sigma, self.dt, self.mu = size, theta, sigma, dt, mu
        self.rng = rng if rng is not None else np.random.default_rng()
        self.state = np.full(size, mu, dtype=np.float64)

    def reset(self) -> None:
        self.state[:] = self.mu

    def sample(self) -> np.ndarray:
        self.state += self.theta * (self.mu - self.state) * self.dt + self.sigma * math.sqrt(self.dt) * self.rng.standard_normal(self.size)
        return self.state.copy()
