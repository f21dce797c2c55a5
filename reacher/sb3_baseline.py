"""Stable-Baselines3's DDPG with the thesis' settings: the external yardstick for our baseline."""

from __future__ import annotations

import numpy as np

from reacher.profiles import Hyperparameters


def sb3_ddpg(env_id: str, hyperparameters: Hyperparameters = Hyperparameters(), seed: int = 0, device: str = "cpu",
             **env_kwargs):
    """An SB3 ``DDPG`` matched to ours: network sizes, learning rates, τ, γ, batch, replay size,
    warm-up, one gradient step per environment step, and the same Ornstein-Uhlenbeck noise.

    SB3's critic takes the action at its input layer (ours, Lillicrap's, at the second), and it
    has no L2 term on the critic's output weights: those are the differences left.
    """
    import gymnasium as gym
    from stable_baselines3 import DDPG as SB3DDPG
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise

    import reacher  # noqa: F401

    hp = hyperparameters
    env = gym.make(env_id, **env_kwargs)
    size = env.action_space.shape[0]
    noise = OrnsteinUhlenbeckActionNoise(mean=np.zeros(size), sigma=hp.ou_sigma * np.ones(size), theta=hp.ou_theta,
                                         dt=hp.ou_dt)
    return SB3DDPG("MlpPolicy", env, learning_rate=hp.actor_learning_rate, buffer_size=hp.replay_size,
                   learning_starts=hp.warmup_steps, batch_size=hp.batch_size, tau=hp.tau, gamma=hp.gamma,
                   train_freq=1, gradient_steps=1, action_noise=noise, seed=seed, device=device, verbose=0,
                   policy_kwargs={"net_arch": {"pi": list(hp.actor_hidden), "qf": list(hp.critic_hidden)}})
