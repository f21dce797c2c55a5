"""Beyond the thesis: many arms feeding one learner with large batches (FastTD3, Seo et al. 2025;
Parallel Q-Learning, Li et al. 2023), the modern answer to "parallel DDPG".

The thesis parallelised DDPG with workers that each own an environment and update shared
networks. Here the parallelism is in the data: ``num_envs`` arms step as one batch
(``PlanarReacherVecEnv``, one call for all of them), their transitions go into one replay memory,
and one learner makes ``updates_per_step`` large-batch updates per vector step. Per update:

    draw B rows (s, a, G, s_b, c) with n-step returns         (VectorReplayBuffer)
    y = G + c · min_j Q'_j(s_b, clip(μ'(s_b) + clip(ε)))     (twin critics, smoothed target action)
    minimise Σ_j (1/B) Σ (y − Q_j(s, a))²                     (critics, and the encoder from frames)
    every second update: maximise Q_1(s, μ(s)); θ' ← τθ + (1 − τ)θ'   (TD3's delayed actor)

Arm i explores with its own fixed σ_i, spread evenly over ``exploration_scales`` (FastTD3). From
frames, one encoder is shared by actor and critic and trained by the critic's loss, the actor on
its features detached (the pixel learner's design); with ``conv_output="keypoints"`` it ends in a
spatial soft-argmax, so its features are positions in the image, and with ``reconstruction_weight``
the critic's loss gains a spatial autoencoder's (a linear decoder redraws the frame from them).

Seeded runs on the CPU are reproducible, across interruptions too: checkpoints are written
between vector steps and hold the arms and their generators.
"""

from __future__ import annotations

import copy
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from reacher.learning.algorithms.drq_ddpg import random_shift
from reacher.learning.algorithms.learner import Learner
from reacher.learning.checkpoints import load_checkpoint, save_checkpoint
from reacher.learning.episodes import Episode
from reacher.learning.networks import (
    ActorHead, AngleFeatures, CriticHead, EncodedActor, EncodedCritic, FrameDecoder, conv_front, is_frame_space,
    soft_update,
)
from reacher.learning.replay import VectorReplayBuffer
from reacher.profiles import VECTOR_LEARNER, Hyperparameters
from reacher.registry import make_vec_env

TARGET_NOISE, TARGET_NOISE_CLIP, POLICY_DELAY = 0.2, 0.5, 2
"""TD3's target policy smoothing and actor delay (Fujimoto et al. 2018)."""

VECTOR_ENVIRONMENTS = ("reacher/PlanarReacher-v0", "reacher/PixelPlanarReacher-v0")


class VectorisedDDPG(Learner):
    """TD3-style DDPG on ``num_envs`` planar arms at once (see the module's docstring).

    :param env_id: ``reacher/PlanarReacher-v0`` (states) or ``reacher/PixelPlanarReacher-v0`` (frames)
    :param hyperparameters: :class:`reacher.profiles.Hyperparameters` (this learner's:
        ``get_hyperparameters(**VECTOR_LEARNER)``, from frames ``VECTOR_PIXEL_LEARNER``)
    :param seed: seeds the networks, the replay sampling, the noise and the arms
    :param device: torch device of networks and replay memory
    :param env_kwargs: passed to the vector environment (``background_noise``)
    """

    in_thesis = False
    default_overrides = VECTOR_LEARNER

    def __init__(self, env_id: str, hyperparameters: Hyperparameters = Hyperparameters(), seed: int = 0,
                 device: torch.device | str = "cpu", env_kwargs: dict | None = None) -> None:
        if env_id not in VECTOR_ENVIRONMENTS:
            raise ValueError(f"vectorised_ddpg steps the planar arms as one batch; env_id={env_id!r}, "
                             f"expected one of {VECTOR_ENVIRONMENTS}")
        hp = self.hp = hyperparameters
        self.device, self.seed, self.num_envs = torch.device(device), seed, hp.num_envs
        self.env = make_vec_env(env_id, hp.num_envs, max_episode_steps=hp.max_episode_steps, **(env_kwargs or {}))
        space, action_dim = self.env.single_observation_space, self.env.single_action_space.shape[0]
        torch.manual_seed(seed)
        frames = is_frame_space(space)
        if frames:
            self.encoder: nn.Module = conv_front(space.shape, hp).to(self.device)
        else:
            self.encoder = AngleFeatures() if hp.angle_input == "cos_sin" else nn.Identity()
        features = getattr(self.encoder, "features", space.shape[0])
        if hp.reconstruction_weight and not frames:
            raise ValueError(f"reconstruction_weight={hp.reconstruction_weight} redraws frames; {env_id} gives states")
        # nn.Identity without reconstruction: no parameters, and the same checkpoint layout
        self.decoder: nn.Module = (FrameDecoder(features, space.shape).to(self.device) if hp.reconstruction_weight
                                   else nn.Identity())
        self.critic = CriticHead(features, action_dim, hp, twins=2 if hp.twin_critics else 1).to(self.device)
        self.critic_target = copy.deepcopy(self.critic)
        self.actor = ActorHead(features, action_dim, hp).to(self.device)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_optimizer = torch.optim.Adam([*self.encoder.parameters(), *self.critic.parameters(),
                                                  *self.decoder.parameters()],
                                                 lr=hp.critic_learning_rate)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=hp.actor_learning_rate)
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        self.memory = VectorReplayBuffer(hp.replay_size, hp.num_envs, space.shape,
                                         torch.uint8 if frames else torch.float32, action_dim, hp.n_step, hp.gamma,
                                         self.device, self.generator)
        low, high = hp.exploration_scales
        self.sigmas = torch.linspace(low, high, hp.num_envs, device=self.device)[:, None]
        self.rng = np.random.default_rng([seed, 1])
        self.observations, _ = self.env.reset(seed=seed * hp.num_envs)
        self.returns, self.lengths = np.zeros(hp.num_envs), np.zeros(hp.num_envs, dtype=np.int64)
        self.step, self.updates = 0, 0
        self.records: list[Episode] = []
        self.wall_time = 0.0

    @torch.no_grad()
    def act(self, observations: Any, explore: bool = True) -> np.ndarray:
        """μ(s_i) + 𝒩(0, σ_i²) for every arm i, clipped to [-1, 1]; uniformly random in the warm-up."""
        if explore and self.hp.random_warmup and self.step < self.hp.warmup_steps:
            return self.rng.uniform(-1.0, 1.0, size=(self.num_envs, 2)).astype(np.float32)
        actions = self.actor(self.encoder(torch.as_tensor(observations, device=self.device)))
        if explore:
            noise = torch.as_tensor(self.rng.standard_normal(actions.shape), dtype=torch.float32, device=self.device)
            actions = actions + self.sigmas * noise
        return actions.clamp(-1.0, 1.0).cpu().numpy()

    def update(self, observations, actions, returns, bootstrap_observations, continuations) -> None:
        """One update of the critics (and encoder); every ``POLICY_DELAY``-th also of actor and targets."""
        hp = self.hp
        if hp.augmentation_pad:
            observations = random_shift(observations, self.generator, hp.augmentation_pad)
            bootstrap_observations = random_shift(bootstrap_observations, self.generator, hp.augmentation_pad)
        features = self.encoder(observations)
        with torch.no_grad():  # y = G + c min_j Q'_j(s_b, clip(μ'(s_b) + clipped noise))
            bootstrap_features = self.encoder(bootstrap_observations)
            next_actions = self.actor_target(bootstrap_features)
            noise = torch.randn(next_actions.shape, generator=self.generator, device=self.device) * TARGET_NOISE
            next_actions = (next_actions + noise.clamp(-TARGET_NOISE_CLIP, TARGET_NOISE_CLIP)).clamp(-1.0, 1.0)
            targets = returns + continuations * self.critic_target(bootstrap_features, next_actions).min(dim=0).values
        critic_loss = ((self.critic(features, actions) - targets) ** 2).mean(dim=1).sum()
        if hp.reconstruction_weight:  # Finn et al. 2016: the keypoints must redraw the (shifted) frame
            critic_loss = critic_loss + hp.reconstruction_weight * self.decoder.loss(features, observations)
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()
        self.updates += 1
        if self.updates % POLICY_DELAY:
            return
        self.critic.requires_grad_(False)  # the actor's step moves the actor only
        actor_loss = -self.critic(features.detach(), self.actor(features.detach()))[0].mean()
        self.actor_optimizer.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_optimizer.step()
        self.critic.requires_grad_(True)
        soft_update(self.critic_target, self.critic, hp.tau)  # θ' ← τθ + (1 − τ)θ'
        soft_update(self.actor_target, self.actor, hp.tau)

    def learn(self, total_steps: int, checkpoint: Path | None = None, progress: bool = True,
              checkpoint_every: float = 30.0) -> list[Episode]:
        """Train until ``total_steps`` environment steps (all arms together); one row per finished episode."""
        saved = load_checkpoint(checkpoint)
        if saved is not None:
            self.load_state_dict(saved)
        hp = self.hp
        bar = tqdm(total=total_steps, initial=self.step, desc="vectorised DDPG", unit="step", disable=not progress)
        last_save, started = time.monotonic(), time.monotonic() - self.wall_time
        try:
            while self.step < total_steps:
                actions = self.act(self.observations)
                observations, rewards, terminated, truncated, info = self.env.step(actions)
                ended = terminated | truncated
                # s' of a finished arm is its last observation, not the next episode's first
                next_observations = observations
                if ended.any():
                    next_observations = observations.copy()
                    next_observations[ended] = info["final_obs"][ended]
                self.memory.add(self.observations, actions, rewards, next_observations, terminated, truncated)
                self.observations = observations
                self.step += self.num_envs
                self.wall_time = time.monotonic() - started
                self.record_episodes(rewards, terminated, ended)
                if self.step > hp.warmup_steps:
                    for _ in range(hp.updates_per_step):
                        self.update(*self.memory.sample(hp.batch_size))
                bar.update(self.num_envs)
                if ended.any() and self.records:
                    bar.set_postfix(success=f"{np.mean([r[1] for r in self.records[-100:]]):.2f}")
                if checkpoint is not None and (time.monotonic() - last_save > checkpoint_every
                                               or self.step >= total_steps):
                    save_checkpoint(checkpoint, self.state_dict())
                    last_save = time.monotonic()
        finally:
            bar.close()
        return self.records

    def record_episodes(self, rewards: np.ndarray, terminated: np.ndarray, ended: np.ndarray) -> None:
        self.returns += rewards
        self.lengths += 1
        for arm in np.flatnonzero(ended):
            self.records.append(Episode(len(self.records), bool(terminated[arm]), float(self.returns[arm]),
                                        int(self.lengths[arm]), self.step, self.wall_time, int(arm)))
        self.returns[ended], self.lengths[ended] = 0.0, 0

    def actor_cpu(self) -> EncodedActor:
        return EncodedActor(copy.deepcopy(self.encoder), copy.deepcopy(self.actor)).cpu().eval()

    def critic_cpu(self) -> EncodedCritic:
        return EncodedCritic(copy.deepcopy(self.encoder), copy.deepcopy(self.critic)).cpu().eval()

    MODULES = ("encoder", "decoder", "critic", "critic_target", "actor", "actor_target", "critic_optimizer",
               "actor_optimizer")

    def state_dict(self) -> dict[str, Any]:
        """Everything a resumed run needs to go on exactly as if it had not stopped."""
        return {**{name: getattr(self, name).state_dict() for name in self.MODULES},
                "memory": self.memory.state_dict(), "generator": self.generator.get_state(),
                "rng": self.rng.bit_generator.state, "arms": self.env.unwrapped.state_dict(),
                "observations": self.observations, "episode_returns": self.returns, "episode_lengths": self.lengths,
                "step": self.step, "updates": self.updates, "records": self.records, "wall_time": self.wall_time,
                "hyperparameters": self.hp}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["hyperparameters"] != self.hp:
            raise ValueError(f"the checkpoint was written with {state['hyperparameters']}, not {self.hp}")
        for name in self.MODULES:
            getattr(self, name).load_state_dict(state[name])
        self.memory.load_state_dict(state["memory"])
        self.generator.set_state(state["generator"])
        self.rng.bit_generator.state = state["rng"]
        self.env.unwrapped.load_state_dict(state["arms"])
        self.observations, self.returns, self.lengths = (state["observations"], state["episode_returns"],
                                                         state["episode_lengths"])
        self.step, self.updates, self.records, self.wall_time = (state["step"], state["updates"], state["records"],
                                                                  state["wall_time"])
