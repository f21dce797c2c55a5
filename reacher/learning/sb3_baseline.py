"""Stable-Baselines3's DDPG with the thesis' settings: the external yardstick for our baseline."""

from __future__ import annotations

import numpy as np

from reacher.profiles import Hyperparameters
from reacher.registry import make_env


def sb3_ddpg(env_id: str, hyperparameters: Hyperparameters = Hyperparameters(), seed: int = 0, device: str = "cpu",
             **env_kwargs):
    """An SB3 ``DDPG`` matched to ours: network sizes, learning rates, τ, γ, batch, replay size,
    warm-up, one gradient step per environment step, and the same Ornstein-Uhlenbeck noise.

    SB3's critic takes the action at its input layer (ours, Lillicrap's, at the second), and it
    has no L2 term on the critic's output weights: those are the differences left.
    """
    from stable_baselines3 import DDPG as SB3DDPG
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise

    hp = hyperparameters
    env = make_env(env_id, **env_kwargs)
    size = env.action_space.shape[0]
    noise = OrnsteinUhlenbeckActionNoise(mean=np.zeros(size), sigma=hp.ou_sigma * np.ones(size), theta=hp.ou_theta,
                                         dt=hp.ou_dt)
    return SB3DDPG("MlpPolicy", env, learning_rate=hp.actor_learning_rate, buffer_size=hp.replay_size,
                   learning_starts=hp.warmup_steps, batch_size=hp.batch_size, tau=hp.tau, gamma=hp.gamma,
                   train_freq=1, gradient_steps=1, action_noise=noise, seed=seed, device=device, verbose=0,
                   policy_kwargs={"net_arch": {"pi": list(hp.actor_hidden), "qf": list(hp.critic_hidden)}})


PENDULUM_HYPERPARAMETERS = {"actor_learning_rate": 1e-3, "critic_learning_rate": 1e-3, "tau": 0.005, "gamma": 0.98,
                            "batch_size": 256, "replay_size": 200_000, "warmup_steps": 1000, "critic_l2": 1e-9,
                            "random_warmup": True}
"""Settings for Pendulum-v1 given to both implementations (those of RL Zoo's DDPG, which learns
it in 20 000 steps; the reacher's τ = 0.001 and learning rates of 1e-4 are far slower there).
The L2 term is all but switched off and the warm-up acts at random, as SB3 does."""
PENDULUM_TEST_EPISODES = 10
"""Test episodes of each implementation's deterministic policy on Pendulum-v1 (200 steps each)."""


def compare_on_pendulum(steps: int, seed: int = 0, test_episodes: int = PENDULUM_TEST_EPISODES):
    """Our DDPG and SB3's, matched, trained ``steps`` on ``Pendulum-v1``: their episode returns
    while learning and the mean return of their deterministic policies afterwards."""
    import pandas as pd
    from stable_baselines3.common.monitor import Monitor

    from reacher.profiles import get_hyperparameters
    from reacher.learning.training import evaluate_actor, train

    hp = get_hyperparameters(**PENDULUM_HYPERPARAMETERS)
    ours = train("ddpg", "Pendulum-v1", steps=steps, seed=seed, device="cpu", progress=False, **PENDULUM_HYPERPARAMETERS)
    ours_test = evaluate_actor(ours.actor, "Pendulum-v1", episodes=test_episodes, seed=seed + 1000)
    model = sb3_ddpg("Pendulum-v1", hp, seed=seed)
    model.set_env(Monitor(model.get_env().envs[0].env))
    model.learn(steps)
    monitor = model.get_env().envs[0]
    sb3_curve = pd.DataFrame({"return": monitor.get_episode_rewards(), "step": np.cumsum(monitor.get_episode_lengths())})

    def sb3_policy(observation):
        return model.predict(observation, deterministic=True)[0]

    from reacher.learning.evaluation import evaluate_policy

    sb3_test = evaluate_policy(sb3_policy, "Pendulum-v1", episodes=test_episodes, seed=seed + 1000)
    curves = pd.concat([ours.record[["step", "return"]].assign(implementation="ours"),
                        sb3_curve.assign(implementation="Stable-Baselines3")], ignore_index=True)
    tests = pd.DataFrame([("ours", ours_test.mean_return, ours_test.returns.std()),
                          ("Stable-Baselines3", sb3_test.mean_return, sb3_test.returns.std())],
                         columns=["implementation", "test return (mean)", "test return (SD)"])
    return curves, tests
