"""Distributed DDPG: lst:asyncDDPG, one worker process per environment, locked updates.

Each worker stores (s, a, R) with the one-step target R computed from the target networks when
the transition is collected; every 5 steps or at a terminal state it updates critic and actor on
its small buffer while holding a lock, soft-updates the targets, and empties the buffer: a
distributed replay memory rather than a fully asynchronous algorithm, as the thesis puts it.

In the process schedule runs are seeded but not reproducible step for step: the order in which
workers take the lock depends on the operating system's scheduling. The lockstep schedule
(:func:`distributed_ddpg_lockstep`) fixes that order: rank by rank, every environment step.
"""

from __future__ import annotations


import numpy as np
import torch

from reacher.learning.algorithms.lockstep import LockstepWorkers
from reacher.learning.algorithms.workers import ParallelDDPG, SharedNetworks, WorkerContext, WorkerSetup
from reacher.learning.networks import soft_update
from reacher.profiles import Hyperparameters


def locked_update(shared: SharedNetworks, states: torch.Tensor, actions: torch.Tensor, returns: torch.Tensor,
                  hp: Hyperparameters, update_actor: bool = True) -> None:
    """The update block of lst:asyncDDPG on one worker's buffer, called while holding the lock:
    critic, then actor (against the critic just updated), then both targets."""
    actor, critic = shared.actor, shared.critic
    # critic: Σ ∇_θQ (R_i − Q(s_i, a_i; θ_Q))², plus the L2 term on its output weights
    critic_loss = ((returns - critic(states, actions)) ** 2).sum() + hp.critic_l2 * critic.output.weight.pow(2).sum()
    shared.critic_optimizer.zero_grad()
    critic_loss.backward()
    shared.critic_optimizer.step()
    if update_actor:
        # actor: Σ ∇_a Q(s_i, μ(s_i; θ_μ); θ_Q) ∇_θμ μ(s_i; θ_μ)
        actor_loss = -critic(states, actor(states)).sum()
        shared.actor_optimizer.zero_grad()
        actor_loss.backward()  # (the critic's gradients it leaves are zeroed before they are used)
        shared.actor_optimizer.step()
    soft_update(shared.critic_target, critic, hp.tau)                          # θ_Q⁻ ← τθ_Q + (1 − τ)θ_Q⁻
    soft_update(shared.actor_target, actor, hp.tau)                            # θ_μ⁻ ← τθ_μ + (1 − τ)θ_μ⁻


def distributed_ddpg_worker(rank: int, setup: WorkerSetup) -> None:
    """One actor thread of lst:asyncDDPG, line by line."""
    worker = WorkerContext(rank, setup)
    shared, hp, total_steps, wall_time, lock = setup.shared, setup.hp, setup.total_steps, setup.wall_time, setup.lock
    actor, actor_target, critic_target = shared.actor, shared.actor_target, shared.critic_target
    buffer: list[tuple] = []
    while not worker.done():                                                   # while T < T_max do
        t = 0
        state, _ = worker.env.reset()                                          # get state s_t
        worker.noise.reset()
        episode_return, terminal = 0.0, False
        while True:                                                            # repeat
            action, stored = worker.act(actor, state)                          # a_t = μ(s_t; θ_μ) + ε𝒩
            next_state, reward, terminal, truncated, _ = worker.env.step(action)   # r_{t+1}, s_{t+1}
            with torch.no_grad():                                              # R_t
                s_next = torch.as_tensor(next_state, dtype=torch.float32)
                bootstrap = 0.0 if terminal else float(critic_target(s_next, actor_target(s_next)))
            buffer.append((state, stored, reward + hp.gamma * bootstrap))      # store (s_t, a_t, R_t)
            if t % hp.update_every == 0 or terminal:
                states, actions, returns = (torch.as_tensor(np.array(column), dtype=torch.float32)
                                            for column in zip(*buffer))
                with lock:
                    locked_update(shared, states, actions, returns, hp, worker.actor_learns())  # critic, actor, targets
                worker.count_update()
                buffer.clear()                                                 # empty buffer
            t += 1                                                             # t = t + 1
            step = worker.count_step()                                         # T = T + 1
            state, episode_return = next_state, episode_return + float(reward)
            if terminal or truncated or step >= total_steps:                   # until t > 1000 or terminal
                break
        if terminal or truncated:
            worker.report(terminal, episode_return, t, step, wall_time)


def distributed_ddpg_lockstep(shared: SharedNetworks, workers: LockstepWorkers, hp: Hyperparameters) -> None:
    """lst:asyncDDPG with the workers in lockstep (:mod:`reacher.learning.algorithms.lockstep`): all act and
    store R_t at once, then each takes its turn in rank order, which is the lock's order.

    With ``hp.worker_replay`` (beyond the thesis) each worker keeps its transitions in a
    replay memory of its own and updates on ``update_every × batch_size`` drawn from it, their
    R_t computed from the target networks when drawn, instead of on its buffer."""
    actor, actor_target, critic_target = shared.actor, shared.actor_target, shared.critic_target
    while not workers.done():                                                  # while T < T_max do
        if workers.round is None:  # (else a round cut by the budget or a checkpoint goes on)
            round_ = workers.step(actor)                                      # a_t = μ(s_t; θ_μ) + ε𝒩; r_{t+1}, s_{t+1}
            if not hp.worker_replay:  # (with replay R_t is computed when drawn)
                with torch.no_grad():                                          # R_t, every worker at once
                    s_next = workers.observations(round_.final_states)
                    bootstrap = critic_target(s_next, actor_target(s_next)).double().cpu().numpy()
                round_.targets = round_.rewards + hp.gamma * np.where(round_.terminals, 0.0, bootstrap)
        for worker in workers.turns():                                         # each worker, in rank order
            if worker.memory is None:
                worker.buffer.append((worker.state, worker.stored, worker.target))  # store (s_t, a_t, R_t)
            else:  # (beyond the thesis: into its replay memory instead, R_t computed when drawn)
                worker.memory.add(worker.state, worker.stored, worker.reward, worker.next_state,
                                  0.0 if worker.terminal else hp.gamma)
            if worker.t % hp.update_every == 0 or worker.terminal:
                states, actions, returns = workers.tensors(worker) if worker.memory is None else \
                    workers.replayed(worker, actor_target, critic_target)   # (or 5 × 32 replayed (s, a, R))
                locked_update(shared, states, actions, returns, hp, workers.actor_learns())  # critic, actor, targets
                workers.count_update()
                worker.buffer.clear()                                          # empty buffer
            workers.count_step(worker)                                         # t = t + 1, T = T + 1


class DistributedDDPG(ParallelDDPG):
    """Distributed DDPG with ``hyperparameters.workers`` workers (16 by default): worker processes,
    or one process in lockstep (``hyperparameters.schedule``)."""

    name = "DistributedDDPG"
    worker = staticmethod(distributed_ddpg_worker)
    lockstep = staticmethod(distributed_ddpg_lockstep)
    locked = True
