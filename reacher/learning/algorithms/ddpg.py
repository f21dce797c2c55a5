"""DDPG, the thesis' baseline: lst:ddpg (Lillicrap et al. 2015) with keras-rl's semantics.

keras-rl's DDPGAgent, which the thesis used: a replay memory of 100 000 transitions, minibatches
of 32, no updates in the first 1000 steps, one update of critic and actor per step, the target
networks soft-updated with τ after every update, Ornstein-Uhlenbeck noise reset at the start of
each episode, MSE critic loss (plus the thesis' L2 penalty on the critic's output weights).

Chosen: reaching the target is terminal, the step limit is not (the target bootstraps there).
The actor's output, what the memory stores and where the noise starts are hyperparameters
(``actor_output``, ``stored_action``, ``ou_reset``; their docstrings say what was measured).

Seeded runs on the CPU are reproducible exactly, across interruptions too: checkpoints are
written between episodes and hold the networks, optimisers, replay memory, noise and every
random generator, the environment's included.
"""

from __future__ import annotations

import copy
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from reacher.learning.algorithms.learner import Learner
from reacher.learning.checkpoints import load_checkpoint, save_checkpoint
from reacher.learning.episodes import Episode
from reacher.learning.exploration import OrnsteinUhlenbeckNoise, performed_and_stored
from reacher.learning.networks import Actor, Critic, actor_and_critic, is_frame_space, soft_update, to_action_space
from reacher.profiles import Hyperparameters
from reacher.learning.replay import FrameReplayBuffer, ReplayBuffer
from reacher.registry import make_env


class DDPG(Learner):
    """The DDPG baseline on one environment.

    :param env_id: a registered Gymnasium id with Box observations and actions
    :param hyperparameters: :class:`reacher.profiles.Hyperparameters`
    :param seed: seeds the networks, the replay sampling, the noise and the environment
    :param device: torch device of networks and replay memory
    :param env_kwargs: passed to ``gymnasium.make``
    """

    def __init__(self, env_id: str, hyperparameters: Hyperparameters = Hyperparameters(), seed: int = 0,
                 device: torch.device | str = "cpu", env_kwargs: dict | None = None) -> None:
        hp = self.hp = hyperparameters
        self.device, self.seed = torch.device(device), seed
        self.env = make_env(env_id, hp.max_episode_steps, **(env_kwargs or {}))
        observation_space, action_dim = self.env.observation_space, self.env.action_space.shape[0]
        self.action_low = self.env.action_space.low.astype(np.float64)
        self.action_high = self.env.action_space.high.astype(np.float64)
        torch.manual_seed(seed)
        actor, critic = actor_and_critic(observation_space, action_dim, hp)  # conv fronts where it observes frames
        self.actor, self.critic = actor.to(self.device), critic.to(self.device)
        self.actor_target, self.critic_target = copy.deepcopy(self.actor), copy.deepcopy(self.critic)
        self.actor_optimizer = torch.optim.Adam(self.actor.trained_parameters(), lr=hp.actor_learning_rate,
                                                fused=True)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=hp.critic_learning_rate, fused=True)
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        self.memory = FrameReplayBuffer(hp.replay_size, observation_space.shape, action_dim, self.device,
                                        self.generator) \
            if is_frame_space(observation_space) else \
            ReplayBuffer(hp.replay_size, observation_space.shape[0], action_dim, self.device, self.generator)
        self.noise = OrnsteinUhlenbeckNoise(action_dim, hp.ou_theta, hp.ou_sigma, hp.ou_dt,
                                            rng=np.random.default_rng([seed, 1]), reset=hp.ou_reset)
        self.env.reset(seed=seed)  # seeds the environment's generator; episodes reset without a seed
        self.env.action_space.seed(seed)
        self.step = 0
        self.records: list[Episode] = []
        self.wall_time = 0.0

    def actor_cpu(self) -> Actor:
        return copy.deepcopy(self.actor).cpu().eval()

    def critic_cpu(self) -> Critic:
        return copy.deepcopy(self.critic).cpu().eval()

    @torch.no_grad()
    def act(self, state: np.ndarray, explore: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """μ(s) plus the exploration noise: (the action performed, clipped to [-1, 1] on the actor's
        own scale; the action the replay memory keeps, clipped or not as ``hp.stored_action`` says)."""
        if explore and self.hp.random_warmup and self.step < self.hp.warmup_steps:
            action = self.noise.rng.uniform(-1.0, 1.0, size=self.noise.size)
            return action, action
        action = self.actor(torch.as_tensor(state, dtype=torch.float32, device=self.device)).cpu().numpy()
        if explore:
            action = action + self.noise.sample()
        return performed_and_stored(action, self.hp.stored_action)

    def to_env_action(self, action: np.ndarray) -> np.ndarray:
        return to_action_space(action, self.action_low, self.action_high)

    def update(self, states, actions, rewards, next_states, terminals) -> tuple[torch.Tensor, torch.Tensor]:
        """One update of critic, actor and targets on a minibatch (the body of lst:ddpg's loop).

        Returns the two losses as tensors: reading them as numbers would make a CUDA step wait."""
        hp = self.hp
        with torch.no_grad():  # y_i = r_i + γ Q'(s_{i+1}, μ'(s_{i+1}))
            targets = rewards + hp.gamma * (1.0 - terminals) * self.critic_target(
                next_states, self.actor_target(next_states))
        # critic: minimise (1/N) Σ (y_i − Q(s_i, a_i))², plus L2 on the weights into the output neuron
        critic_loss = torch.mean((targets - self.critic(states, actions)) ** 2) \
            + hp.critic_l2 * self.critic.output.weight.pow(2).sum()
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()
        # actor: follow ∇_a Q(s, a)|a=μ(s) ∇_θ μ(s), i.e. minimise −Q(s, μ(s))
        for parameter in self.critic.parameters():
            parameter.requires_grad_(False)
        actor_loss = -self.critic(states, self.actor(states)).mean()
        if self.step > hp.actor_delay_steps:
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_optimizer.step()
        for parameter in self.critic.parameters():
            parameter.requires_grad_(True)
        # targets: θ' ← τθ + (1 − τ)θ'
        soft_update(self.critic_target, self.critic, hp.tau)
        soft_update(self.actor_target, self.actor, hp.tau)
        return critic_loss.detach(), actor_loss.detach()

    def learn(self, total_steps: int, checkpoint: Path | None = None, progress: bool = True,
              checkpoint_every: float = 30.0) -> list[Episode]:
        """Train until ``total_steps`` environment steps; returns one row per finished episode."""
        saved = load_checkpoint(checkpoint)
        if saved is not None:
            self.load_state_dict(saved)
        bar = tqdm(total=total_steps, initial=self.step, desc="DDPG", unit="step", disable=not progress)
        last_save, started = time.monotonic(), time.monotonic() - self.wall_time
        try:
            while self.step < total_steps:
                self.noise.reset()  # a new random process 𝒩 for each episode
                state, _ = self.env.reset()
                episode_return, length, terminated = 0.0, 0, False
                while True:
                    action, stored = self.act(state)  # a_t = μ(s_t) + 𝒩_t
                    next_state, reward, terminated, truncated, _ = self.env.step(self.to_env_action(action))
                    self.memory.add(state, stored, reward, next_state, terminated)
                    self.step += 1
                    if self.step > self.hp.warmup_steps:
                        self.update(*self.memory.sample(self.hp.batch_size))
                    state, episode_return, length = next_state, episode_return + float(reward), length + 1
                    if terminated or truncated or self.step >= total_steps:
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

    def state_dict(self) -> dict[str, Any]:
        """Everything a resumed run needs to go on exactly as if it had not stopped."""
        modules = ("actor", "critic", "actor_target", "critic_target", "actor_optimizer", "critic_optimizer")
        return {
            **{name: getattr(self, name).state_dict() for name in modules},
            "memory": self.memory.state_dict(), "generator": self.generator.get_state(),
            "noise": (self.noise.state.copy(), self.noise.rng.bit_generator.state),
            "env_rng": self.env.unwrapped.np_random.bit_generator.state,
            "step": self.step, "records": self.records, "wall_time": self.wall_time, "hyperparameters": self.hp,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["hyperparameters"] != self.hp:
            raise ValueError(f"the checkpoint was written with {state['hyperparameters']}, not {self.hp}")
        for name in ("actor", "critic", "actor_target", "critic_target", "actor_optimizer", "critic_optimizer"):
            getattr(self, name).load_state_dict(state[name])
        self.memory.load_state_dict(state["memory"])
        self.generator.set_state(state["generator"])
        self.noise.state[:], self.noise.rng.bit_generator.state = state["noise"][0], state["noise"][1]
        self.env.unwrapped.np_random.bit_generator.state = state["env_rng"]
        self.step, self.records, self.wall_time = state["step"], state["records"], state["wall_time"]
