"""Beyond the thesis: a DDPG that learns from pixels and leaves the corner (DrQ-v2's recipe,
Yarats et al. 2021, on the thesis' task).

Every end-to-end actor of the thesis' design ended at a corner of the action square: each network
had its own conv front, the actor's trained only through the critic's ∂Q/∂a, whose sign is the same
for almost every frame, so all states were driven into one tanh corner within a few hundred updates
and stayed there (tanh′ ≈ 1e-8). Here, as in DrQ-v2:

- one encoder, trained by the critic's loss alone; the actor reads its features detached
  (``encoder="shared"``; ``"separate"`` gives the actor a front of its own, trained through ∂Q/∂a);
- each head behind a Linear → 50 + LayerNorm + tanh trunk, on frames centred to x/255 − 0.5;
- a linear actor output with Hausknecht & Stone's inverting gradients where DrQ-v2 has tanh: with
  tanh one action sat at its bound on every frame within a few hundred updates here;
- a replay memory of uint8 frames holding n-step returns; a larger batch; twin critics with the
  target action smoothed (TD3); Gaussian exploration that decays; random shifts of the frames.

Each is a hyperparameter (``reacher.profiles.PIXEL_LEARNER`` holds this learner's values, with
their sources); notebook 06 ablates them one at a time. As in DrQ-v2 the next state's features
come from the online encoder (no target encoder) and the next action from the online actor
(no target actor); only the critics' heads have targets.

Seeded runs on the CPU are reproducible exactly, across interruptions too: checkpoints are
written between episodes (where no n-step row is pending).
"""

from __future__ import annotations

import copy
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from reacher.learning.algorithms.drq_ddpg import random_shift
from reacher.learning.algorithms.learner import Learner
from reacher.learning.checkpoints import load_checkpoint, save_checkpoint
from reacher.learning.episodes import Episode
from reacher.learning.networks import (
    ActorHead, CriticHead, EncodedActor, EncodedCritic, conv_front, is_frame_space, soft_update, to_action_space,
)
from reacher.learning.replay import FrameReplayBuffer, NStepReturns
from reacher.profiles import PIXEL_LEARNER, Hyperparameters
from reacher.registry import make_env

TARGET_NOISE, TARGET_NOISE_CLIP = 0.2, 0.5
"""TD3's target policy smoothing (Fujimoto et al. 2018), with ``twin_critics``."""


class SharedEncoderDDPG(Learner):
    """DDPG from frames with one encoder shared by actor and critic (see the module's docstring).

    :param env_id: a registered Gymnasium id whose observations are uint8 frames (H, W, C)
    :param hyperparameters: :class:`reacher.profiles.Hyperparameters` (this learner's:
        ``get_hyperparameters(**PIXEL_LEARNER)``)
    :param seed: seeds the networks, the replay sampling, the shifts, the noise and the environment
    :param device: torch device of networks and replay memory
    :param env_kwargs: passed to ``gymnasium.make``
    """

    in_thesis = False
    frames_only = True
    default_overrides = PIXEL_LEARNER

    def __init__(self, env_id: str, hyperparameters: Hyperparameters = Hyperparameters(), seed: int = 0,
                 device: torch.device | str = "cpu", env_kwargs: dict | None = None) -> None:
        hp = self.hp = hyperparameters
        self.device, self.seed = torch.device(device), seed
        self.env = make_env(env_id, hp.max_episode_steps, **(env_kwargs or {}))
        space, action_dim = self.env.observation_space, self.env.action_space.shape[0]
        if not is_frame_space(space):
            raise ValueError(f"shared_encoder_ddpg learns from uint8 frames (H, W, C); {env_id} observes {space}")
        self.action_low = self.env.action_space.low.astype(np.float64)
        self.action_high = self.env.action_space.high.astype(np.float64)
        torch.manual_seed(seed)
        self.encoder = conv_front(space.shape, hp).to(self.device)
        # "separate": the thesis' design, the actor's own front trained through ∂Q/∂a
        self.actor_encoder = None if hp.encoder == "shared" else conv_front(space.shape, hp).to(self.device)
        self.critic = CriticHead(self.encoder.features, action_dim, hp,
                                 twins=2 if hp.twin_critics else 1).to(self.device)
        self.critic_target = copy.deepcopy(self.critic)
        self.actor = ActorHead(self.encoder.features, action_dim, hp).to(self.device)
        self.critic_optimizer = torch.optim.Adam([*self.encoder.parameters(), *self.critic.parameters()],
                                                 lr=hp.critic_learning_rate, fused=True)
        actor_parameters = [*self.actor.parameters(), *(self.actor_encoder.parameters() if self.actor_encoder else ())]
        self.actor_optimizer = torch.optim.Adam(actor_parameters, lr=hp.actor_learning_rate, fused=True)
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        # rows (s, a, G, s_b, c): the terminal column holds the bootstrap's discount c
        self.memory = FrameReplayBuffer(hp.replay_size, space.shape, action_dim, self.device, self.generator)
        self.returns = NStepReturns(hp.n_step, hp.gamma)
        self.rng = np.random.default_rng([seed, 1])
        self.env.reset(seed=seed)  # seeds the environment's generator; episodes reset without a seed
        self.step = 0
        self.records: list[Episode] = []
        self.wall_time = 0.0

    def actor_features(self, frames: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        """What the actor reads: the shared encoder's ``features``, detached, or its own front's."""
        return features.detach() if self.actor_encoder is None else self.actor_encoder(frames)

    def actor_cpu(self) -> EncodedActor:
        encoder = self.encoder if self.actor_encoder is None else self.actor_encoder
        return EncodedActor(copy.deepcopy(encoder), copy.deepcopy(self.actor)).cpu().eval()

    def critic_cpu(self) -> EncodedCritic:
        return EncodedCritic(copy.deepcopy(self.encoder), copy.deepcopy(self.critic)).cpu().eval()

    def sigma(self) -> float:
        """The exploration's σ now: from the first of ``gaussian_sigma`` to the second, linearly."""
        start, end = self.hp.gaussian_sigma
        return end + (start - end) * max(0.0, 1.0 - self.step / self.hp.exploration_decay_steps)

    @torch.no_grad()
    def act(self, frame: np.ndarray, explore: bool = True) -> np.ndarray:
        """μ(s) + 𝒩(0, σ²), clipped to [-1, 1]; uniformly random during the warm-up."""
        if explore and self.hp.random_warmup and self.step < self.hp.warmup_steps:
            return self.rng.uniform(-1.0, 1.0, size=self.action_low.shape)
        frames = torch.as_tensor(frame, device=self.device)
        features = self.encoder(frames) if self.actor_encoder is None else self.actor_encoder(frames)
        action = self.actor(features).cpu().numpy().astype(np.float64)
        if explore:
            action = action + self.sigma() * self.rng.standard_normal(action.shape)
        return np.clip(action, -1.0, 1.0)

    def update(self, frames, actions, returns, bootstrap_frames, continuations) -> tuple[torch.Tensor, torch.Tensor]:
        """One update of encoder and critics, of the actor, and of the critics' targets."""
        hp = self.hp
        if hp.augmentation_pad:
            frames = random_shift(frames, self.generator, hp.augmentation_pad)
            bootstrap_frames = random_shift(bootstrap_frames, self.generator, hp.augmentation_pad)
        features = self.encoder(frames)
        with torch.no_grad():  # y_i = G_i + c_i min_j Q'_j(s_b, μ(s_b) + clipped noise)
            bootstrap_features = self.encoder(bootstrap_frames)
            next_actions = self.actor(self.actor_features(bootstrap_frames, bootstrap_features))
            if hp.twin_critics:
                noise = torch.randn(next_actions.shape, generator=self.generator, device=self.device) * TARGET_NOISE
                next_actions = next_actions + noise.clamp(-TARGET_NOISE_CLIP, TARGET_NOISE_CLIP)
            next_actions = next_actions.clamp(-1.0, 1.0)  # a linear head's (actor_output="inverting") may overshoot
            targets = returns + continuations * self.critic_target(bootstrap_features, next_actions).min(dim=0).values
        # critics and encoder: minimise Σ_j (1/N) Σ_i (y_i − Q_j(s_i, a_i))² (+ the thesis' L2 where set)
        critic_loss = ((self.critic(features, actions) - targets) ** 2).mean(dim=1).sum()
        if hp.critic_l2:
            critic_loss = critic_loss + hp.critic_l2 * sum(q[-1].weight.pow(2).sum() for q in self.critic.qs)
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()
        # actor: minimise −min_j Q_j(s, μ(s)) on the features it reads; the critics stay as they are
        self.critic.requires_grad_(False)
        actor_loss = -self.critic(features.detach(),
                                  self.actor(self.actor_features(frames, features))).min(dim=0).values.mean()
        self.actor_optimizer.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_optimizer.step()
        self.critic.requires_grad_(True)
        soft_update(self.critic_target, self.critic, hp.tau)  # θ' ← τθ + (1 − τ)θ'
        return critic_loss.detach(), actor_loss.detach()

    def learn(self, total_steps: int, checkpoint: Path | None = None, progress: bool = True,
              checkpoint_every: float = 30.0) -> list[Episode]:
        """Train until ``total_steps`` environment steps; returns one row per finished episode."""
        saved = load_checkpoint(checkpoint)
        if saved is not None:
            self.load_state_dict(saved)
        hp = self.hp
        bar = tqdm(total=total_steps, initial=self.step, desc="shared-encoder DDPG", unit="step", disable=not progress)
        last_save, started = time.monotonic(), time.monotonic() - self.wall_time
        try:
            while self.step < total_steps:
                frame, _ = self.env.reset()
                episode_return, length, terminated = 0.0, 0, False
                while True:
                    action = self.act(frame)
                    next_frame, reward, terminated, truncated, _ = self.env.step(self.to_env_action(action))
                    self.step += 1
                    over = terminated or truncated or self.step >= total_steps
                    for row in self.returns.add(frame, action, reward, next_frame, terminated, over):
                        self.memory.add(*row)
                    if self.step > hp.warmup_steps and self.step % hp.update_every == 0:
                        self.update(*self.memory.sample(hp.batch_size))
                    frame, episode_return, length = next_frame, episode_return + float(reward), length + 1
                    if over:
                        break
                bar.update(length)
                self.wall_time = time.monotonic() - started
                if terminated or truncated:
                    self.records.append(Episode(len(self.records), bool(terminated), episode_return, length, self.step,
                                                self.wall_time, 0))
                    bar.set_postfix(success=f"{np.mean([r[1] for r in self.records[-25:]]):.2f}")
                if checkpoint is not None and (time.monotonic() - last_save > checkpoint_every
                                               or self.step >= total_steps):
                    save_checkpoint(checkpoint, self.state_dict())
                    last_save = time.monotonic()
        finally:
            bar.close()
        return self.records

    def to_env_action(self, action: np.ndarray) -> np.ndarray:
        return to_action_space(action, self.action_low, self.action_high)

    MODULES = ("encoder", "actor_encoder", "critic", "critic_target", "actor", "critic_optimizer", "actor_optimizer")

    def state_dict(self) -> dict[str, Any]:
        """Everything a resumed run needs to go on exactly as if it had not stopped."""
        return {**{name: getattr(self, name).state_dict() for name in self.MODULES if getattr(self, name) is not None},
                "memory": self.memory.state_dict(), "generator": self.generator.get_state(),
                "rng": self.rng.bit_generator.state, "env_rng": self.env.unwrapped.np_random.bit_generator.state,
                "step": self.step, "records": self.records, "wall_time": self.wall_time, "hyperparameters": self.hp}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["hyperparameters"] != self.hp:
            raise ValueError(f"the checkpoint was written with {state['hyperparameters']}, not {self.hp}")
        for name in self.MODULES:
            if getattr(self, name) is not None:
                getattr(self, name).load_state_dict(state[name])
        self.memory.load_state_dict(state["memory"])
        self.generator.set_state(state["generator"])
        self.rng.bit_generator.state = state["rng"]
        self.env.unwrapped.np_random.bit_generator.state = state["env_rng"]
        self.step, self.records, self.wall_time = state["step"], state["records"], state["wall_time"]
