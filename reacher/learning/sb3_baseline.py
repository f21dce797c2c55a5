"""Stable-Baselines3's DDPG with the thesis' settings: the external yardstick for our baseline;
and, beyond the thesis, SB3's TD3 and SAC on its reacher (:func:`train_sb3`)."""

from __future__ import annotations

import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from reacher.learning.episodes import Episode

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


def silent_logger():
    """An SB3 logger that writes nothing: SB3's default, even at ``verbose=0``, makes a folder
    ``SB3-<time>`` in the temporary folder at every ``learn()``."""
    from stable_baselines3.common.logger import Logger

    return Logger(folder=None, output_formats=[])


def compare_on_pendulum(steps: int, seed: int = 0, test_episodes: int = PENDULUM_TEST_EPISODES):
    """Our DDPG and SB3's, matched, trained ``steps`` on ``Pendulum-v1``: their episode returns
    while learning and the mean return of their deterministic policies afterwards."""
    import pandas as pd
    from stable_baselines3.common.monitor import Monitor

    from reacher.profiles import get_hyperparameters
    from reacher.learning.training import evaluate_actor, train

    hp = get_hyperparameters(**PENDULUM_HYPERPARAMETERS)
    ours = train("ddpg", "Pendulum-v1", steps=steps, seed=seed, device="cpu", progress=False,
                 **PENDULUM_HYPERPARAMETERS)
    ours_test = evaluate_actor(ours.actor, "Pendulum-v1", episodes=test_episodes, seed=seed + 1000)
    model = sb3_ddpg("Pendulum-v1", hp, seed=seed)
    model.set_env(Monitor(model.get_env().envs[0].env))
    model.set_logger(silent_logger())
    model.learn(steps)
    monitor = model.get_env().envs[0]
    sb3_curve = pd.DataFrame({"return": monitor.get_episode_rewards(),
                              "step": np.cumsum(monitor.get_episode_lengths())})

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


# Beyond the thesis: today's standard algorithms on its reacher, as Stable-Baselines3 ships them

SB3_ALGORITHMS: dict[str, str] = {"sb3_td3": "TD3", "sb3_sac": "SAC"}
"""Method name → Stable-Baselines3 class: TD3 (Fujimoto et al. 2018) and SAC (Haarnoja et al. 2018)."""
SB3_NETWORKS = [400, 300]
"""Actor and critic hidden layers: our DDPG's (Lillicrap's; SB3's TD3 default too, SAC's is 256-256)."""
SB3_SETTINGS: dict[str, str] = {
    "sb3_td3": "SB3 2.x defaults (lr 1e-3, batch 256, buffer 1 M, 100 random steps, τ 0.005, γ 0.99, policy delay 2, "
               "target noise 0.2) with the TD3 paper's exploration noise N(0, 0.1) (SB3's default is none); 400-300",
    "sb3_sac": "SB3 2.x defaults (lr 3e-4, batch 256, buffer 1 M, 100 random steps, τ 0.005, γ 0.99, entropy "
               "coefficient learned); 400-300 (SB3's default is 256-256)",
}
"""What each one runs with, as its table row states it."""
SB3_CHUNK_STEPS = 10_000
"""Steps between checkpoints of an SB3 training (model and replay memory: 8-10 MB for SAC up to
60 000 steps, the memory gzip'd; SB3 preallocates all its 1 M transitions and pickles them, 59 MB of
mostly zeros)."""


class EpisodeLog(gym.Wrapper):
    """Records every finished episode as an :class:`reacher.learning.episodes.Episode` (success is
    a terminal step: the reachers terminate at the target only), counting steps from ``step``."""

    def __init__(self, env: gym.Env, records: list, step: int = 0, wall_time: float = 0.0) -> None:
        super().__init__(env)
        self.records, self.step_count, self.episode_return, self.length = records, step, 0.0, 0
        self.started = time.monotonic() - wall_time

    def reset(self, **kwargs):
        self.episode_return, self.length = 0.0, 0  # an episode cut by a resumption is not recorded
        return self.env.reset(**kwargs)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        self.step_count, self.length, self.episode_return = (self.step_count + 1, self.length + 1,
                                                             self.episode_return + float(reward))
        if terminated or truncated:
            self.records.append(Episode(len(self.records), bool(terminated), self.episode_return, self.length,
                                        self.step_count, self.elapsed(), 0))
        return observation, reward, terminated, truncated, info

    def elapsed(self) -> float:
        return time.monotonic() - self.started


def sb3_class(method: str) -> type:
    """The Stable-Baselines3 class of ``method`` (a key of :data:`SB3_ALGORITHMS`)."""
    import stable_baselines3

    if method not in SB3_ALGORITHMS:
        raise ValueError(f"unknown Stable-Baselines3 method {method!r}; expected one of {sorted(SB3_ALGORITHMS)}")
    return getattr(stable_baselines3, SB3_ALGORITHMS[method])


def sb3_model(method: str, env: gym.Env, seed: int, device: str):
    """A fresh Stable-Baselines3 TD3 or SAC (``method``: a key of :data:`SB3_ALGORITHMS`) on ``env``
    with :data:`SB3_SETTINGS`."""
    from stable_baselines3.common.noise import NormalActionNoise

    cls, kwargs = sb3_class(method), {}
    if method == "sb3_td3":
        size = env.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(size), 0.1 * np.ones(size))
    return cls("MlpPolicy", env, seed=seed, device=device, verbose=0, policy_kwargs={"net_arch": list(SB3_NETWORKS)},
               **kwargs)


def train_sb3(method: str, env_id: str, steps: int, seed: int = 0, checkpoint: Path | None = None,
              progress: bool = True, device: str = "cpu", max_episode_steps: int | None = None,
              checkpoint_every_steps: int = SB3_CHUNK_STEPS):
    """Train SB3's TD3 or SAC for ``steps`` environment steps, checkpointing every
    ``checkpoint_every_steps`` (model, replay memory, record); a later call with the same
    ``checkpoint`` goes on from it (the episode it cut starts anew; the run is seeded but not
    reproducible across a resumption). Returns (the model, the learning record as
    ``train(...).record`` has it, the training's wall time)."""
    import gzip
    import io

    import pandas as pd

    from reacher.learning.checkpoints import load_checkpoint, save_checkpoint
    from reacher.learning.episodes import RECORD_COLUMNS

    if not (isinstance(steps, int) and steps > 0):
        raise ValueError(f"steps={steps!r}; expected a positive int")
    cls, saved = sb3_class(method), load_checkpoint(checkpoint)
    if saved is not None and (saved["method"], saved["env_id"]) != (method, env_id):
        raise ValueError(f"the checkpoint {checkpoint} was written by {saved['method']} on {saved['env_id']}, "
                         f"not {method} on {env_id}")
    records: list = [] if saved is None else [Episode(*row) for row in saved["records"]]
    env = EpisodeLog(make_env(env_id, max_episode_steps), records,
                     *(() if saved is None else (saved["step"], saved["wall_time"])))
    if saved is None:
        model = sb3_model(method, env, seed, device)
    else:  # (its action noise and every setting come back with it)
        model = cls.load(io.BytesIO(saved["model"]), env=env, device=device)
        model.load_replay_buffer(io.BytesIO(gzip.decompress(saved["replay"])))
    model.set_logger(silent_logger())
    bar = tqdm(total=steps, initial=min(model.num_timesteps, steps), desc=SB3_ALGORITHMS[method], unit="step",
               disable=not progress)
    try:
        while model.num_timesteps < steps:
            model.learn(min(checkpoint_every_steps, steps - model.num_timesteps), reset_num_timesteps=False)
            bar.update(min(model.num_timesteps, steps) - bar.n)
            if checkpoint is not None:
                model_bytes, replay_bytes = io.BytesIO(), io.BytesIO()
                model.save(model_bytes)
                model.save_replay_buffer(replay_bytes)
                save_checkpoint(checkpoint, {"method": method, "env_id": env_id, "model": model_bytes.getvalue(),
                                             "replay": gzip.compress(replay_bytes.getvalue(), compresslevel=1),
                                             "records": [list(r) for r in records],
                                             "step": env.step_count, "wall_time": env.elapsed()})
    finally:
        bar.close()
    return model, pd.DataFrame(records, columns=RECORD_COLUMNS), env.elapsed()
