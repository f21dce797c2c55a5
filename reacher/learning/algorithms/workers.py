"""What the distributed and the asynchronous DDPG share: parameters in shared memory, worker
processes, and the parent that watches them, shows progress and writes checkpoints.

Python threads do not run in parallel under the GIL, so the thesis' "threads" are processes here,
whose networks, target networks and Adam moments live in shared memory, as in PyTorch's A3C
examples. They start from a fork server (:func:`worker_context`), fresh as ``spawn`` would start
them but without each importing torch again. The global step counter T is a shared integer, and
so is the number of updates that the workers made (Adam's step count must equal it: its state is
shared too).
"""

from __future__ import annotations

import copy
import queue
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import gymnasium as gym
import numpy as np
import torch
import torch.multiprocessing as mp
from torch import nn
from tqdm.auto import tqdm

from reacher.learning.algorithms.learner import Learner
from reacher.learning.checkpoints import check_resumable, load_checkpoint, save_checkpoint
from reacher.learning.episodes import Episode
from reacher.learning.exploration import OrnsteinUhlenbeckNoise, performed_and_stored
from reacher.learning.networks import actor_and_critic
from reacher.profiles import Hyperparameters
from reacher.registry import make_env


class SharedAdam(torch.optim.Adam):
    """Adam whose moments and step counts live in shared memory, so that all workers' updates
    move the same optimiser state (updated without a lock by Hogwild! workers). Fused: one kernel
    for all parameters, 0.5 ms a step against the loop's 2.3 ms (``bench/bench_lockstep.py``)."""

    def __init__(self, parameters: Any, lr: float) -> None:
        super().__init__(parameters, lr=lr, fused=True)
        for group in self.param_groups:
            for parameter in group["params"]:
                state = self.state[parameter]
                state["step"] = torch.zeros((), dtype=torch.float32).share_memory_()
                state["exp_avg"] = torch.zeros_like(parameter, memory_format=torch.preserve_format).share_memory_()
                state["exp_avg_sq"] = torch.zeros_like(parameter, memory_format=torch.preserve_format).share_memory_()

    def load_shared(self, state_dict: dict) -> None:
        """Copy a saved state into the shared tensors in place (``load_state_dict`` would replace them)."""
        saved = state_dict["state"]
        for index, parameter in enumerate(p for group in self.param_groups for p in group["params"]):
            for key in ("step", "exp_avg", "exp_avg_sq"):
                self.state[parameter][key].copy_(saved[index][key])


class SharedNetworks:
    """θ_μ, θ_Q, θ_μ⁻, θ_Q⁻ and their optimisers, which every worker updates: in shared memory for
    worker processes (``processes=True``), on ``device`` for the lockstep schedule's one process."""

    def __init__(self, observation_space: gym.Space, action_dim: int, hp: Hyperparameters, seed: int,
                 device: torch.device | str = "cpu", processes: bool = True) -> None:
        torch.manual_seed(seed)
        actor, critic = actor_and_critic(observation_space, action_dim, hp)  # conv fronts for frames
        self.actor, self.critic = actor.to(device), critic.to(device)
        self.actor_target, self.critic_target = copy.deepcopy(self.actor), copy.deepcopy(self.critic)
        if processes:
            for network in (self.actor, self.critic, self.actor_target, self.critic_target):
                network.share_memory()
            self.actor_optimizer = SharedAdam(self.actor.trained_parameters(), hp.actor_learning_rate)
            self.critic_optimizer = SharedAdam(self.critic.parameters(), hp.critic_learning_rate)
        else:
            self.actor_optimizer = torch.optim.Adam(self.actor.trained_parameters(), lr=hp.actor_learning_rate,
                                                    fused=True)
            self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=hp.critic_learning_rate, fused=True)

    def state_dict(self) -> dict[str, Any]:
        names = ("actor", "critic", "actor_target", "critic_target", "actor_optimizer", "critic_optimizer")
        return {name: copy.deepcopy(getattr(self, name).state_dict()) for name in names}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        with torch.no_grad():
            for name in ("actor", "critic", "actor_target", "critic_target"):
                for parameter, saved in zip(getattr(self, name).parameters(), state[name].values()):
                    parameter.copy_(saved)
        for name in ("actor_optimizer", "critic_optimizer"):
            optimizer = getattr(self, name)
            if isinstance(optimizer, SharedAdam):
                optimizer.load_shared(state[name])
            else:
                optimizer.load_state_dict(state[name])


@dataclass(frozen=True)
class WorkerSetup:
    """What every worker process of a run starts with, its rank apart."""

    env_id: str
    env_kwargs: dict
    hp: Hyperparameters
    seed: int
    shared: SharedNetworks
    counter: Any
    """T, the steps of all workers together (a shared ``multiprocessing.Value``)."""
    updates: Any
    """The updates of all workers together (a shared ``multiprocessing.Value``)."""
    total_steps: int
    records: Any
    """The queue the workers put their finished :class:`Episode` rows on."""
    wall_time: float
    """The training's wall time before this start (a resumed run's earlier attempts)."""
    lock: Any = None
    """The lock around every update (the distributed variant's), or None."""


class WorkerContext:
    """What a worker process needs: its environment, its noise 𝒩 and scale ε, the counter T and
    the count of updates."""

    def __init__(self, rank: int, setup: WorkerSetup) -> None:
        hp, seed = setup.hp, setup.seed
        torch.set_num_threads(1)  # many workers share the cores; one thread each
        torch.manual_seed(seed * 1000 + rank)
        self.rank, self.hp, self.counter, self.updates = rank, hp, setup.counter, setup.updates
        self.total_steps, self.records = setup.total_steps, setup.records
        self.env = make_env(setup.env_id, hp.max_episode_steps, **setup.env_kwargs)
        self.env.reset(seed=seed * 1000 + rank)
        self.noise = OrnsteinUhlenbeckNoise(self.env.action_space.shape[0], hp.ou_theta, hp.ou_sigma, hp.ou_dt,
                                            rng=np.random.default_rng([seed, rank, 1]), reset=hp.ou_reset)
        self.epsilon = hp.exploration_scale(rank)
        self.started = time.monotonic()

    @torch.no_grad()
    def act(self, actor: nn.Module, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """μ(s) + ε𝒩: (the action performed, clipped to the action space [-1, 1]; the action the
        buffer keeps, clipped or not as ``hp.stored_action`` says)."""
        action = actor(torch.as_tensor(state, dtype=torch.float32)).numpy() + self.epsilon * self.noise.sample()
        return performed_and_stored(action, self.hp.stored_action)

    def count_step(self) -> int:
        with self.counter.get_lock():
            self.counter.value += 1
            return self.counter.value

    def count_update(self) -> None:
        with self.updates.get_lock():
            self.updates.value += 1

    def done(self) -> bool:
        return self.counter.value >= self.total_steps

    def actor_learns(self) -> bool:
        """Past ``hp.actor_delay_steps``: until then only the critic is updated."""
        return self.counter.value >= self.hp.actor_delay_steps

    def report(self, success: bool, episode_return: float, length: int, step: int, wall_time_offset: float) -> None:
        self.records.put(Episode(-1, bool(success), float(episode_return), int(length), int(step),
                                 wall_time_offset + time.monotonic() - self.started, self.rank))


def read_without_lock(value: Any) -> int:
    """A shared ``multiprocessing.Value`` as the parent reads it: without its lock, which a worker
    killed inside ``count_step`` holds forever (the parent would wait on it instead of reporting
    the death). An aligned 64-bit read is atomic; the parent only shows and checkpoints it."""
    return value.get_obj().value


def worker_context(preload: tuple[str, ...] = ()) -> Any:
    """The multiprocessing context of worker processes: ``forkserver``. Its server, started the
    first time a process asks for it, imports torch, this package and ``preload`` once and forks
    each worker from itself: a new process that copies nothing of its parent (unlike ``fork``) and
    does not import torch anew (unlike ``spawn``). The first call's ``preload`` holds for the
    server's life. The server keeps the environment and folder it started with (the workers read
    no variable of it; the experiment runner's pool hands its processes the parent's). Beside a
    two-process sweep on 2 cores (``bench/bench_worker_start.py``): 16 workers ready in
    10.2–10.5 s against 56–57 s spawned; a smoke run of two workers 7.4 s against 30.2 s spawned
    (with ``torch._dynamo`` preloaded; 11.3 s against 20.8 s without, an earlier run)."""
    context = mp.get_context("forkserver")
    # torch._dynamo: torch imports it at a process' first optimiser step, seconds on these cores
    context.set_forkserver_preload(["reacher.learning.algorithms", "torch._dynamo", *preload])
    # the server's start (seconds of imports) with a process that does nothing: an interrupt then
    # leaves behind no forked worker that no parent watches
    idle = context.Process(target=time.sleep, args=(0,))
    idle.start()
    idle.join()
    return context


def run_workers(name: str, worker: Callable, networks: SharedNetworks, env_id: str, env_kwargs: dict,
                hp: Hyperparameters, seed: int, total_steps: int, checkpoint: Path | None, progress: bool,
                locked: bool = False, checkpoint_every: float = 30.0) -> tuple[list[Episode], float]:
    """Start ``hp.workers`` processes running ``worker``, watch them until T reaches
    ``total_steps``, and return the episode records and the training's wall time (its earlier
    attempts' too). Resumes from ``checkpoint`` if it exists.

    A worker that dies stops the others and raises ``RuntimeError``; the checkpoint written before
    keeps what was computed.
    """
    saved = load_checkpoint(checkpoint)
    records: list[Episode] = []
    start_step, start_updates, wall_time = 0, 0, 0.0
    if saved is not None:
        check_resumable(saved, checkpoint, "processes", hp)
        networks.load_state_dict(saved["networks"])
        records, start_step, start_updates, wall_time = (saved["records"], saved["step"], saved["updates"],
                                                         saved["wall_time"])
    context = worker_context()
    counter, updates = context.Value("q", start_step), context.Value("q", start_updates)
    episodes = context.Queue()

    def save() -> None:
        if checkpoint is not None:
            save_checkpoint(checkpoint, {"networks": networks.state_dict(), "records": records,
                                         "step": min(read_without_lock(counter), total_steps),
                                         "updates": read_without_lock(updates),
                                         "wall_time": elapsed(),
                                         "hyperparameters": hp})

    started = time.monotonic()
    elapsed = lambda: wall_time + time.monotonic() - started  # noqa: E731
    if start_step >= total_steps:
        return records, wall_time
    setup = WorkerSetup(env_id, env_kwargs, hp, seed, networks, counter, updates, total_steps, episodes, wall_time,
                        context.Lock() if locked else None)
    processes = [context.Process(target=worker, name=f"{name}-worker-{rank}", daemon=True, args=(rank, setup))
                 for rank in range(hp.workers)]
    for process in processes:
        process.start()
    bar = tqdm(total=total_steps, initial=start_step, desc=name, unit="step", disable=not progress)
    last_save = time.monotonic()

    def drain(timeout: float) -> None:
        try:
            while True:
                records.append(Episode(len(records), *episodes.get(timeout=timeout)[1:]))
                timeout = 0.0
        except queue.Empty:
            pass

    try:
        while any(p.is_alive() for p in processes):
            drain(0.2)
            bar.update(min(read_without_lock(counter), total_steps) - bar.n)
            if records:
                bar.set_postfix(success=f"{np.mean([r[1] for r in records[-25:]]):.2f}")
            failed = [p for p in processes if p.exitcode not in (None, 0)]
            if failed:
                save()
                raise RuntimeError(f"{name}: worker {failed[0].name} died with exit code {failed[0].exitcode}; "
                                   f"the last checkpoint keeps the run so far")
            if time.monotonic() - last_save > checkpoint_every:
                save()
                last_save = time.monotonic()
        drain(0.5)
        save()
    except KeyboardInterrupt:
        save()
        raise
    finally:
        for process in processes:
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(5)
        bar.close()
        episodes.close()
    return records, elapsed()


class ParallelDDPG(Learner):
    """What the distributed and the asynchronous variant share as classes: shared networks, the
    worker function (``worker``) run by :func:`run_workers` in the process schedule, and the
    lockstep body (``lockstep``) run by :func:`reacher.learning.algorithms.lockstep.run_lockstep`."""

    name: str
    worker: Callable
    lockstep: Callable
    local_copies = False
    """Whether each worker learns from copies θ′ of the shared networks (the asynchronous variant)."""
    locked = False
    """Whether its worker processes update under one lock (the distributed variant)."""
    parallel = True

    @classmethod
    def devices_for(cls, hp: Hyperparameters) -> tuple[str, ...]:
        """The devices a run can use: worker processes update shared CPU memory; one lockstep
        process keeps every network on any device."""
        return ("cpu", "cuda") if hp.schedule == "lockstep" else ("cpu",)

    @classmethod
    def cores_for(cls, hp: Hyperparameters) -> int:
        """The cores a run keeps busy: one per worker process, or the one lockstep process."""
        return 1 if hp.schedule == "lockstep" else hp.workers

    def __init__(self, env_id: str, hyperparameters: Hyperparameters = Hyperparameters(), seed: int = 0,
                 device: torch.device | str = "cpu", env_kwargs: dict | None = None) -> None:
        if torch.device(device).type not in self.devices_for(hyperparameters):
            raise ValueError(f"device={device!r}: the {self.name} worker processes update shared CPU memory, as the "
                             f"thesis' did (it ran reinforcement learning on CPUs only); use device='cpu', or "
                             f"schedule='lockstep', whose one process runs on any device")
        if hyperparameters.worker_replay and hyperparameters.schedule != "lockstep":
            raise ValueError(f"worker_replay={hyperparameters.worker_replay} is built for schedule='lockstep', not "
                             f"{hyperparameters.schedule!r}")
        self.env_id, self.hp, self.seed, self.env_kwargs = env_id, hyperparameters, seed, env_kwargs or {}
        self.device = torch.device(device)
        env = make_env(env_id, hyperparameters.max_episode_steps, **self.env_kwargs)
        self.networks = SharedNetworks(env.observation_space, env.action_space.shape[0], hyperparameters, seed,
                                       self.device, processes=hyperparameters.schedule == "processes")
        self.wall_time = 0.0
        """The training's wall time up to its last step, after :meth:`learn`."""

    def actor_cpu(self) -> nn.Module:
        return copy.deepcopy(self.networks.actor).cpu().eval()

    def critic_cpu(self) -> nn.Module:
        return copy.deepcopy(self.networks.critic).cpu().eval()

    def learn(self, total_steps: int, checkpoint: Path | None = None, progress: bool = True,
              checkpoint_every: float = 30.0) -> list[Episode]:
        if self.hp.schedule == "lockstep":
            from reacher.learning.algorithms.lockstep import run_lockstep

            records, self.wall_time = run_lockstep(self.name, self.lockstep, self.networks, self.env_id,
                                                   self.env_kwargs, self.hp, self.seed, total_steps, checkpoint,
                                                   progress, self.device, self.local_copies, checkpoint_every)
        else:
            records, self.wall_time = run_workers(self.name, self.worker, self.networks, self.env_id, self.env_kwargs,
                                                  self.hp, self.seed, total_steps, checkpoint, progress,
                                                  locked=self.locked, checkpoint_every=checkpoint_every)
        return records
