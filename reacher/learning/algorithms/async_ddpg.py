"""Asynchronous DDPG: lst:asyncDDPGHogwild, Hogwild! updates from thread-local copies.

Each worker acts with its own copies θ'_μ, θ'_Q, collects up to 5 rewards, then computes the
n-step returns of A3C bootstrapped from the target networks, accumulates the gradients of critic
and actor with respect to its copies, applies them to the shared parameters without a lock,
soft-updates the shared targets and synchronises its copies.

In the process schedule runs are seeded but not reproducible step for step: lock-free updates
interleave as the operating system schedules the workers. The lockstep schedule
(:func:`async_ddpg_lockstep`) serialises them, rank by rank every environment step: each worker's
copies still miss the updates the others made since its own last one, but no two updates overlap.
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from reacher.learning.algorithms.lockstep import LockstepWorkers, Worker
from reacher.learning.algorithms.workers import ParallelDDPG, SharedNetworks, WorkerContext, WorkerSetup
from reacher.learning.networks import Actor, Critic, copy_parameters, soft_update
from reacher.profiles import Hyperparameters


def n_step_returns(rewards: torch.Tensor, bootstrap: float, gamma: float) -> torch.Tensor:
    """R_i for i = t−1, …, t−n: R ← r_i + γR, starting from R = ``bootstrap`` (0 at a terminal state)."""
    returns = torch.empty_like(rewards)
    running = bootstrap
    for i in range(len(rewards) - 1, -1, -1):
        running = float(rewards[i]) + gamma * running
        returns[i] = running
    return returns


def accumulate_gradients(actor: Actor, critic: Critic, states: torch.Tensor, actions: torch.Tensor,
                         returns: torch.Tensor, hp: Hyperparameters) -> None:
    """Into the copies' ``.grad``: dθ_Q ← Σ_i ∇θ'_Q (R_i − Q(s_i, a_i; θ'_Q))² plus the L2 term, and
    dθ_μ ← Σ_i ∇_a Q(s_i, μ(s_i; θ'_μ); θ'_Q) ∇θ'_μ μ(s_i; θ'_μ), as the gradient of −Q (a loss)."""
    actor.zero_grad(set_to_none=True)
    critic.zero_grad(set_to_none=True)
    critic_loss = ((returns - critic(states, actions)) ** 2).sum() + hp.critic_l2 * critic.output.weight.pow(2).sum()
    critic_loss.backward()
    # only θ'_μ's gradients: the actor's loss must not move the critic (and skipping θ'_Q is cheaper)
    trained = actor.trained_parameters()  # a front shared with the critic is the critic's to train
    actor_gradients = torch.autograd.grad(-critic(states, actor(states)).sum(), trained)
    for parameter, gradient in zip(trained, actor_gradients, strict=True):
        parameter.grad = gradient


def _apply_gradients(local: torch.nn.Module, shared: torch.nn.Module, optimizer: torch.optim.Optimizer,
                     max_norm: float) -> None:
    """Asynchronous (Hogwild!) update: the local gradients, clipped to ``max_norm``, become the
    shared parameters' and the shared optimiser steps, with no lock. Non-finite ones are dropped."""
    norm = torch.nn.utils.clip_grad_norm_(local.parameters(), max_norm)
    if not torch.isfinite(norm):
        return
    for local_parameter, shared_parameter in zip(local.parameters(), shared.parameters()):
        shared_parameter.grad = local_parameter.grad
    optimizer.step()


def hogwild_update(actor: Actor, critic: Critic, shared: SharedNetworks, states: torch.Tensor, actions: torch.Tensor,
                   returns: torch.Tensor, hp: Hyperparameters, actor_learns: bool) -> None:
    """The update block of lst:asyncDDPGHogwild from a worker's copies θ'_μ, θ'_Q: gradients over
    the buffer, the shared networks' asynchronous updates, the targets, the copies synchronised."""
    accumulate_gradients(actor, critic, states, actions, returns, hp)          # dθ_Q, dθ_μ over the buffer
    _apply_gradients(critic, shared.critic, shared.critic_optimizer, hp.max_gradient_norm)  # async. update of θ_Q
    if actor_learns:
        _apply_gradients(actor, shared.actor, shared.actor_optimizer, hp.max_gradient_norm)  # and of θ_μ
    soft_update(shared.critic_target, shared.critic, hp.tau)                    # θ_Q⁻ ← τθ_Q + (1 − τ)θ_Q⁻
    soft_update(shared.actor_target, shared.actor, hp.tau)                      # θ_μ⁻ ← τθ_μ + (1 − τ)θ_μ⁻
    copy_parameters(actor, shared.actor)                                        # θ'_Q ← θ_Q, θ'_μ ← θ_μ
    copy_parameters(critic, shared.critic)


def async_ddpg_worker(rank: int, setup: WorkerSetup) -> None:
    """One actor thread of lst:asyncDDPGHogwild, line by line."""
    worker = WorkerContext(rank, setup)
    shared, hp, total_steps, wall_time = setup.shared, setup.hp, setup.total_steps, setup.wall_time
    actor, critic = copy.deepcopy(shared.actor), copy.deepcopy(shared.critic)  # θ'_μ, θ'_Q
    buffer: list[tuple] = []
    while not worker.done():                                                   # while T < T_max do
        t = 0
        state, _ = worker.env.reset()                                          # get state s_t
        worker.noise.reset()
        episode_return, terminal = 0.0, False
        while True:                                                            # repeat
            action, stored = worker.act(actor, state)                          # a_t = μ(s_t; θ'_μ) + ε𝒩
            next_state, reward, terminal, truncated, _ = worker.env.step(action)   # r_{t+1}, s_{t+1}
            buffer.append((state, stored, reward))                             # store (s_t, a_t, r_{t+1})
            t += 1                                                             # t = t + 1
            step = worker.count_step()                                         # T = T + 1
            state, episode_return = next_state, episode_return + float(reward)
            end = terminal or truncated or step >= total_steps
            if t % hp.update_every == 0 or end:
                with torch.no_grad():                                      # R = 0 or Q(s_{t+1}, μ(s_{t+1}; θ_μ⁻); θ_Q⁻)
                    s_next = torch.as_tensor(next_state, dtype=torch.float32)
                    bootstrap = 0.0 if terminal else float(shared.critic_target(s_next, shared.actor_target(s_next)))
                states, actions, rewards = (torch.as_tensor(np.array(column), dtype=torch.float32)
                                            for column in zip(*buffer))
                returns = n_step_returns(rewards, bootstrap, hp.gamma)         # R ← r_i + γR, i = t−1, …, t−5
                hogwild_update(actor, critic, shared, states, actions, returns, hp, worker.actor_learns())
                worker.count_update()
                buffer.clear()                                                  # empty buffer
            if end:                                                             # until t > 1000 or terminal
                break
        if terminal or truncated:
            worker.report(terminal, episode_return, t, step, wall_time)


def replay_returns(worker: Worker, workers: LockstepWorkers, shared: SharedNetworks, rewards: torch.Tensor,
                   hp: Hyperparameters) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Beyond the thesis (``hp.worker_replay``): the buffer's n-step transitions into the worker's
    replay memory, each with its discounted rewards up to s_{t+1} and its discount γ^(t+1−i) to it
    (0 where s_{t+1} is terminal); then ``update_every × batch_size`` of them drawn, their returns
    bootstrapped from the shared target networks now."""
    partial = n_step_returns(rewards, 0.0, hp.gamma)
    n = len(worker.buffer)
    for i, (state, stored, _) in enumerate(worker.buffer):
        worker.memory.add(state, stored, float(partial[i]), worker.next_state,
                          0.0 if worker.terminal else hp.gamma ** (n - i))
    return workers.replayed(worker, shared.actor_target, shared.critic_target)


def async_ddpg_lockstep(shared: SharedNetworks, workers: LockstepWorkers, hp: Hyperparameters) -> None:
    """lst:asyncDDPGHogwild with the workers in lockstep (:mod:`reacher.learning.algorithms.lockstep`): all
    act at once, each with its own copy θ'_μ, then each takes its turn in rank order.

    With ``hp.worker_replay`` (beyond the thesis) each worker keeps its n-step transitions in a
    replay memory of its own and updates on ``update_every × batch_size`` drawn from it
    (:func:`replay_returns`) instead of on its buffer."""
    def act(states: torch.Tensor) -> torch.Tensor:  # μ(s_t; θ'_μ) of each worker's own copy
        return torch.stack([worker.copies[0](states[worker.rank]) for worker in workers.workers])

    while not workers.done():                                                  # while T < T_max do
        if workers.round is None:  # (else a round cut by the budget or a checkpoint goes on)
            workers.step(act)                                                # a_t = μ(s_t; θ'_μ) + ε𝒩; r_{t+1}, s_{t+1}
        for worker in workers.turns():                                         # each worker, in rank order
            actor, critic = worker.copies                                      # θ'_μ, θ'_Q
            worker.buffer.append((worker.state, worker.stored, worker.reward))  # store (s_t, a_t, r_{t+1})
            step = workers.count_step(worker)                                  # t = t + 1, T = T + 1
            end = worker.terminal or worker.truncated or step >= workers.total_steps
            if worker.t % hp.update_every == 0 or end:
                states, actions, rewards = workers.tensors(worker)
                if worker.memory is not None:  # (beyond the thesis: the returns kept, 5 × 32 replayed instead)
                    states, actions, returns = replay_returns(worker, workers, shared, rewards, hp)
                else:
                    with torch.no_grad():                                  # R = 0 or Q(s_{t+1}, μ(s_{t+1}; θ_μ⁻); θ_Q⁻)
                        s_next = workers.observations(worker.next_state)
                        bootstrap = (0.0 if worker.terminal
                                     else float(shared.critic_target(s_next, shared.actor_target(s_next))))
                    returns = n_step_returns(rewards, bootstrap, hp.gamma)     # R ← r_i + γR, i = t−1, …, t−5
                hogwild_update(actor, critic, shared, states, actions, returns, hp, workers.actor_learns())
                workers.count_update()
                worker.buffer.clear()                                           # empty buffer


class AsyncDDPG(ParallelDDPG):
    """Asynchronous DDPG with ``hyperparameters.workers`` workers (16 by default): worker processes,
    or one process in lockstep (``hyperparameters.schedule``)."""

    name = "AsyncDDPG"
    worker = staticmethod(async_ddpg_worker)
    lockstep = staticmethod(async_ddpg_lockstep)
    local_copies = True
