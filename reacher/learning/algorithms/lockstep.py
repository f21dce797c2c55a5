"""The lockstep schedule of the parallel variants: their W workers in one process.

One environment step of every worker at once: their observations are one batch
(:class:`reacher.envs.PlanarReacherVecEnv`, frames batched too), their actions μ(s) + ε𝒩 are
computed together and their arms stepped together. Then each worker takes its turn, in rank
order, and does what its worker function in the process schedule does after its own step: stores
the transition, counts t and the shared T, updates where its listing says. The run stops when T
reaches the budget, in the middle of a round if it falls there.

This is one fixed, reproducible interleaving of lst:asyncDDPG and lst:asyncDDPGHogwild. For the
distributed variant the lock becomes the order. For the asynchronous one it serialises Hogwild!:
each worker still learns from copies θ′ synchronised after its own previous update, which miss
the updates the others made since (the staleness stays), but no two updates run at once, so the
torn and lost writes of truly concurrent updates do not happen.

Everything lives on ``device`` (CPU or CUDA); the arms are stepped in numpy. A checkpoint, written
between rounds, or between turns on Ctrl-C (which waits for the turn in progress), holds the
networks, the optimisers, every worker's copies, buffer, replay memory (``worker_replay``), noise
and episode, the arms with their generators and the round in progress: a resumed run goes on
exactly as if it had not stopped.
"""

from __future__ import annotations

import copy
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from reacher.learning.checkpoints import check_resumable, load_checkpoint, save_checkpoint
from reacher.learning.episodes import Episode
from reacher.learning.exploration import OrnsteinUhlenbeckNoise, performed_and_stored
from reacher.learning.networks import is_frame_space
from reacher.learning.replay import FrameReturnReplayBuffer, ReturnReplayBuffer, ReturnTargets
from reacher.profiles import Hyperparameters
from reacher.registry import make_vec_env, register_environments


def make_batched_env(env_id: str, num_envs: int, env_kwargs: dict, hp: Hyperparameters) -> gym.vector.VectorEnv:
    """The workers' environments as one batched environment with same-step autoreset (the
    registered vector entry point: ``PlanarReacherVecEnv`` for the planar reachers)."""
    register_environments()
    spec = gym.spec(env_id)
    if spec.vector_entry_point is None:
        raise ValueError(f"schedule='lockstep' steps the workers' environments as one batch, and {env_id!r} has no "
                         f"vector entry point; use schedule='processes' or a batched reacher such as "
                         f"'reacher/PlanarReacher-v0' or 'reacher/PixelPlanarReacher-v0'")
    return make_vec_env(env_id, num_envs, max_episode_steps=hp.max_episode_steps, **env_kwargs)


@dataclass
class Worker:
    """One worker of the lockstep schedule: its ε and 𝒩, its episode so far, its buffer, its copies
    θ′ (the asynchronous variant's), its replay memory (with ``worker_replay``), and the
    transition of its current turn."""

    rank: int
    epsilon: float
    noise: OrnsteinUhlenbeckNoise
    t: int = 0
    episode_return: float = 0.0
    buffer: list = field(default_factory=list)
    copies: tuple[nn.Module, nn.Module] | None = None
    memory: ReturnTargets | None = None
    # this turn's transition (s_t, a_t, r_{t+1}, s_{t+1}); ``target`` is R_t where the variant stores it
    state: Any = None
    stored: Any = None
    reward: float = 0.0
    next_state: Any = None
    terminal: bool = False
    truncated: bool = False
    target: float = 0.0


@dataclass
class Round:
    """One environment step of every worker, taken together; ``next_rank`` is the first worker
    whose turn is still to come."""

    states: np.ndarray
    stored: np.ndarray
    rewards: np.ndarray
    final_states: np.ndarray
    """Each worker's s_{t+1} before any reset (the last observation of an episode that ended)."""
    next_states: np.ndarray
    """The observations the next round acts on (a new episode's first where one ended)."""
    terminals: np.ndarray
    truncations: np.ndarray
    targets: np.ndarray | None = None
    next_rank: int = 0


class LockstepWorkers:
    """The W workers of a lockstep run, the shared step counter T and the count of updates.

    :param env_id: a registered id with a vector entry point
    :param hp: the variant's hyperparameters (``workers``, the noise, the exploration scales)
    :param seed: worker ``i`` seeds its environment with ``1000 · seed + i`` and its noise with
        ``(seed, i, 1)``, as in the process schedule
    :param device: where observations and the stored transitions go as tensors
    """

    def __init__(self, env_id: str, env_kwargs: dict, hp: Hyperparameters, seed: int, device: torch.device,
                 copies_of: Any = None, on_round: Callable[[], None] | None = None) -> None:
        self.hp, self.device, self.on_round = hp, device, on_round
        self.interrupted = False
        self.env = make_batched_env(env_id, hp.workers, env_kwargs, hp)
        self.env.reset(seed=[seed * 1000 + rank for rank in range(hp.workers)])  # each worker's env.reset(seed)
        self.states, _ = self.env.reset()                                         # and its first episode's
        action_dim = self.env.single_action_space.shape[0]
        self.workers = [Worker(rank, hp.exploration_scale(rank),
                               OrnsteinUhlenbeckNoise(action_dim, hp.ou_theta, hp.ou_sigma, hp.ou_dt,
                                                      rng=np.random.default_rng([seed, rank, 1]), reset=hp.ou_reset))
                        for rank in range(hp.workers)]
        for worker in self.workers:
            worker.noise.reset()
            if copies_of is not None:  # θ'_μ, θ'_Q
                worker.copies = (copy.deepcopy(copies_of.actor), copy.deepcopy(copies_of.critic))
        if hp.worker_replay:
            space = self.env.single_observation_space
            for worker in self.workers:
                generator = torch.Generator(device=device).manual_seed(seed * 1000 + worker.rank)
                worker.memory = (FrameReturnReplayBuffer(hp.worker_replay, space.shape, action_dim, device, generator)
                                 if is_frame_space(space) else
                                 ReturnReplayBuffer(hp.worker_replay, space.shape[0], action_dim, device, generator))
        self.T, self.updates, self.total_steps = 0, 0, 0
        self.round: Round | None = None
        self.records: list[Episode] = []
        self.wall_time = 0.0
        self._started = time.monotonic()

    # the shared counters
    def done(self) -> bool:
        return self.T >= self.total_steps

    def actor_learns(self) -> bool:
        """Past ``hp.actor_delay_steps`` of T: until then only the critic is updated."""
        return self.T >= self.hp.actor_delay_steps

    def count_step(self, worker: Worker) -> int:
        """t = t + 1 and T = T + 1 for ``worker``'s turn; returns T."""
        worker.t += 1
        worker.episode_return += worker.reward
        self.T += 1
        return self.T

    def count_update(self) -> None:
        self.updates += 1

    def tensors(self, worker: Worker) -> tuple[torch.Tensor, ...]:
        """``worker``'s buffer as one float32 tensor per column, on the device."""
        return tuple(torch.as_tensor(np.array(column), dtype=torch.float32, device=self.device)
                     for column in zip(*worker.buffer))

    def replayed(self, worker: Worker, actor_target: nn.Module,
                 critic_target: nn.Module) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(states, actions, targets) of ``update_every × batch_size`` transitions drawn from
        ``worker``'s replay memory, the targets from the target networks now."""
        return worker.memory.sample_targets(self.hp.update_every * self.hp.batch_size, actor_target, critic_target)

    def observations(self, states: np.ndarray) -> torch.Tensor:
        """Observations as the networks take them (frames stay uint8: the conv front scales them)."""
        return torch.as_tensor(states, device=self.device)

    # one round
    @torch.no_grad()
    def step(self, policy: Callable[[torch.Tensor], torch.Tensor]) -> Round:
        """a_t = μ(s_t) + ε𝒩 for every worker (``policy``: the batch of observations → the batch of
        μ(s_t)), the arms stepped with a_t clipped to [-1, 1]; the round whose turns come next."""
        if self.on_round is not None:
            self.on_round()
        mu = policy(self.observations(self.states)).cpu().numpy()
        actions = np.stack([mu[w.rank] + w.epsilon * w.noise.sample() for w in self.workers])
        performed, stored = performed_and_stored(actions, self.hp.stored_action)
        next_states, rewards, terminals, truncations, info = self.env.step(performed)
        final_states = info["final_obs"] if "final_obs" in info else next_states
        self.round = Round(self.states, stored,
                           np.asarray(rewards, dtype=np.float64), final_states, next_states,
                           np.asarray(terminals, bool), np.asarray(truncations, bool))
        return self.round

    def turns(self) -> Iterator[Worker]:
        """Each worker's turn in the current round, in rank order, until T reaches the budget. A
        worker's episode that ended is reported (and a new one begun) when its turn is over. A
        Ctrl-C that came during a turn is raised between turns (see :func:`run_lockstep`)."""
        round_ = self.round
        while round_.next_rank < len(self.workers) and not self.done():
            if self.interrupted:
                raise KeyboardInterrupt
            worker = self.workers[round_.next_rank]
            rank = worker.rank
            worker.state, worker.stored = round_.states[rank], round_.stored[rank]
            worker.reward, worker.next_state = float(round_.rewards[rank]), round_.final_states[rank]
            worker.terminal, worker.truncated = bool(round_.terminals[rank]), bool(round_.truncations[rank])
            worker.target = float(round_.targets[rank]) if round_.targets is not None else 0.0
            yield worker
            if worker.terminal or worker.truncated:
                self.records.append(Episode(len(self.records), worker.terminal, worker.episode_return, worker.t, self.T,
                                            self.elapsed(), rank))
                worker.t, worker.episode_return = 0, 0.0
                worker.noise.reset()  # a new random process 𝒩 for the next episode
            round_.next_rank += 1
        if round_.next_rank == len(self.workers):
            self.states, self.round = round_.next_states, None

    def elapsed(self) -> float:
        return self.wall_time + time.monotonic() - self._started

    # checkpoints
    def state_dict(self) -> dict[str, Any]:
        workers = [{"t": w.t, "episode_return": w.episode_return, "buffer": list(w.buffer),
                    "noise": (w.noise.state.copy(), w.noise.rng.bit_generator.state),
                    "copies": None if w.copies is None else [copy.deepcopy(m.state_dict()) for m in w.copies],
                    "memory": None if w.memory is None else {**w.memory.state_dict(),
                                                             "generator": w.memory.generator.get_state()}}
                   for w in self.workers]
        return {"env": self.env.state_dict(), "states": self.states, "workers": workers, "T": self.T,
                "updates": self.updates, "round": None if self.round is None else vars(copy.copy(self.round)),
                "records": [list(r) for r in self.records], "wall_time": self.elapsed()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.env.load_state_dict(state["env"])
        self.states = state["states"]
        for worker, saved in zip(self.workers, state["workers"], strict=True):
            worker.t, worker.episode_return, worker.buffer = saved["t"], saved["episode_return"], list(saved["buffer"])
            worker.noise.state[:], worker.noise.rng.bit_generator.state = saved["noise"]
            if saved["copies"] is not None:
                for module, module_state in zip(worker.copies, saved["copies"], strict=True):
                    module.load_state_dict(module_state)
            if saved.get("memory") is not None:
                worker.memory.load_state_dict(saved["memory"])
                worker.memory.generator.set_state(saved["memory"]["generator"])
        self.T, self.updates = state["T"], state["updates"]
        self.round = None if state["round"] is None else Round(**state["round"])
        self.records, self.wall_time = state["records"], state["wall_time"]
        self._started = time.monotonic()


def run_lockstep(name: str, algorithm: Callable[..., None], networks: Any, env_id: str, env_kwargs: dict,
                 hp: Hyperparameters, seed: int, total_steps: int, checkpoint: Path | None, progress: bool,
                 device: torch.device, local_copies: bool = False,
                 checkpoint_every: float = 30.0) -> tuple[list[Episode], float]:
    """Run ``algorithm(networks, workers, hp)`` (a variant's lockstep body) until T reaches
    ``total_steps`` and return the episode records and the training's wall time (its earlier
    attempts' too). With ``local_copies`` every worker has copies
    θ′ of actor and critic. Resumes from ``checkpoint`` if it exists; saves it every
    ``checkpoint_every`` seconds between rounds, at the end and on Ctrl-C, which waits for the
    turn in progress to finish (in the main thread, where a signal handler can be set)."""
    bar = tqdm(total=total_steps, desc=name, unit="step", disable=not progress)
    last_save = last_shown = time.monotonic()

    def save() -> None:
        if checkpoint is not None:
            save_checkpoint(checkpoint, {"schedule": "lockstep", "networks": networks.state_dict(),
                                         "workers": workers.state_dict(), "step": min(workers.T, total_steps),
                                         "updates": workers.updates, "records": workers.records,
                                         "wall_time": workers.elapsed(), "hyperparameters": hp})

    def between_rounds() -> None:
        nonlocal last_save, last_shown
        now = time.monotonic()
        if now - last_shown > 0.5:
            bar.update(min(workers.T, total_steps) - bar.n)
            if workers.records:
                bar.set_postfix(success=f"{np.mean([r[1] for r in workers.records[-25:]]):.2f}")
            last_shown = now
        if now - last_save > checkpoint_every:
            save()
            last_save = now

    workers = LockstepWorkers(env_id, env_kwargs, hp, seed, device, networks if local_copies else None, between_rounds)
    saved = load_checkpoint(checkpoint)
    if saved is not None:
        check_resumable(saved, checkpoint, "lockstep", hp)
        networks.load_state_dict(saved["networks"])
        workers.load_state_dict(saved["workers"])
    workers.total_steps = total_steps
    bar.update(min(workers.T, total_steps))
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda number, frame: setattr(workers, "interrupted", True)) \
        if in_main_thread else None
    try:
        if not workers.done():
            algorithm(networks, workers, hp)
        save()
    except KeyboardInterrupt:
        save()  # between turns: the checkpoint holds whole updates only
        raise
    finally:
        if in_main_thread:
            signal.signal(signal.SIGINT, previous)
        bar.update(min(workers.T, total_steps) - bar.n)
        bar.close()
    return workers.records, workers.elapsed()
