"""The distributed and the asynchronous variant without chance: their shared optimiser, their
update rule and schedule, their resumption; and the baseline's terminal/truncation handling."""

import copy
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from reacher.learning.algorithms.ddpg import DDPG
from reacher.learning.algorithms.distributed_ddpg import locked_update
from reacher.learning.algorithms.workers import SharedNetworks
from reacher.learning.checkpoints import load_checkpoint
from reacher.profiles import get_hyperparameters
from reacher.learning.training import train

pytestmark = pytest.mark.usefixtures("no_orphans")


def adam_steps(optimizer_state: dict) -> set[int]:
    return {int(state["step"]) for state in optimizer_state["state"].values()}


def expected_updates(algorithm: str, lengths: list[int], successes: list[bool], tail: int) -> int:
    """Updates that one worker's schedule makes over its episodes (lst:asyncDDPG: at t % 5 == 0
    before t counts up, or at a terminal state; lst:asyncDDPGHogwild: at t % 5 == 0 after, or at
    the episode's end), plus the episode that the step limit cut (``tail`` steps)."""
    if algorithm == "distributed_ddpg":
        per_episode = [(length - 1) // 5 + 1 + (success and (length - 1) % 5 != 0)
                       for length, success in zip(lengths, successes)]
        return sum(per_episode) + ((tail - 1) // 5 + 1 if tail else 0)
    return sum(math.ceil(length / 5) for length in lengths) + math.ceil(tail / 5)


@pytest.mark.parametrize("algorithm", ["distributed_ddpg", "async_ddpg"])
def test_one_worker_updates_on_its_schedule_and_adam_counts_every_update(algorithm, tmp_path):
    checkpoint = tmp_path / "run.pt"
    result = train(algorithm, steps=1000, seed=0, workers=1, max_episode_steps=7, checkpoint=checkpoint,
                   progress=False, device="cpu")
    saved = load_checkpoint(checkpoint)
    lengths, successes = result.record["length"].tolist(), result.record["success"].tolist()
    tail = 1000 - sum(lengths)
    assert 0 <= tail < 7 and len(lengths) > 100
    assert saved["updates"] == expected_updates(algorithm, lengths, successes, tail)
    networks = saved["networks"]
    assert adam_steps(networks["critic_optimizer"]) == adam_steps(networks["actor_optimizer"]) == {saved["updates"]}


@pytest.mark.parametrize("algorithm", ["distributed_ddpg", "async_ddpg"])
def test_the_optimiser_state_is_shared_by_the_workers(algorithm, tmp_path):
    """After a run of two workers, the parent's Adam has counted the updates of both. The
    distributed variant updates under its lock, so the counts are equal; the asynchronous one's
    Hogwild! steps may, rarely, lose an increment of Adam's step to a race (the count of updates
    is taken under a lock), so it is held to 1 % (without sharing the parent's count stays 0)."""
    checkpoint = tmp_path / "run.pt"
    train(algorithm, steps=3000, seed=0, workers=2, checkpoint=checkpoint, progress=False, device="cpu")
    saved = load_checkpoint(checkpoint)
    assert saved["updates"] >= 3000 // 5
    for name in ("critic_optimizer", "actor_optimizer"):
        steps = adam_steps(saved["networks"][name])
        if algorithm == "distributed_ddpg":
            assert steps == {saved["updates"]}
        else:
            assert all(0.99 * saved["updates"] <= step <= saved["updates"] for step in steps), (steps, saved["updates"])


def test_a_resumed_parallel_run_goes_on_from_its_checkpoint(tmp_path):
    checkpoint = tmp_path / "run.pt"
    train("distributed_ddpg", steps=1500, seed=2, workers=2, max_episode_steps=100, checkpoint=checkpoint,
          progress=False, device="cpu")
    before = load_checkpoint(checkpoint)
    resumed = train("distributed_ddpg", steps=3000, seed=2, workers=2, max_episode_steps=100, checkpoint=checkpoint,
                    progress=False, device="cpu")
    after = load_checkpoint(checkpoint)
    kept = len(before["records"])
    assert resumed.record.iloc[:kept]["step"].tolist() == [row[4] for row in before["records"]]
    assert (resumed.record.iloc[kept:]["step"] > before["step"]).all() and len(resumed.record) > kept
    # Adam goes on counting from the checkpoint's state: restored, not started again
    assert (adam_steps(after["networks"]["critic_optimizer"]) == {after["updates"]}
            and after["updates"] > before["updates"])
    # a run resumed at its final step trains no more and returns the checkpoint's actor exactly
    again = train("distributed_ddpg", steps=3000, seed=2, workers=2, max_episode_steps=100, checkpoint=checkpoint,
                  progress=False, device="cpu")
    for parameter, saved in zip(again.actor.parameters(), after["networks"]["actor"].values()):
        torch.testing.assert_close(parameter, saved, rtol=0, atol=0)
    assert again.record.equals(resumed.record)


def test_the_distributed_update_follows_its_listing_on_a_hand_made_buffer():
    hp = get_hyperparameters(tau=0.1)
    shared = SharedNetworks(gym.spaces.Box(-1, 1, (4,)), 2, hp, seed=0)
    reference = copy.deepcopy({"actor": shared.actor, "critic": shared.critic, "actor_target": shared.actor_target,
                               "critic_target": shared.critic_target})
    generator = torch.Generator().manual_seed(0)
    states, actions = torch.rand(5, 4, generator=generator) * 2 - 1, torch.rand(5, 2, generator=generator) * 2 - 1
    returns = torch.tensor([0.5, -0.2, 0.1, 0.9, -1.0])
    locked_update(shared, states, actions, returns, hp)

    # the same update by hand, with torch's own Adam: critic first, then the actor against the new critic
    critic, actor = reference["critic"], reference["actor"]
    critic_adam = torch.optim.Adam(critic.parameters(), lr=hp.critic_learning_rate)
    (((returns - critic(states, actions)) ** 2).sum() + hp.critic_l2 * critic.output.weight.pow(2).sum()).backward()
    critic_adam.step()
    actor_adam = torch.optim.Adam(actor.parameters(), lr=hp.actor_learning_rate)
    (-critic(states, actor(states)).sum()).backward()
    actor_adam.step()
    for name in ("actor", "critic"):
        for ours, theirs in zip(getattr(shared, name).parameters(), reference[name].parameters()):
            torch.testing.assert_close(ours, theirs)
        for target, network, old in zip(getattr(shared, f"{name}_target").parameters(), reference[name].parameters(),
                                        reference[f"{name}_target"].parameters()):
            torch.testing.assert_close(target, hp.tau * network + (1 - hp.tau) * old)

    # during the actor's delay only the critic moves
    frozen = [p.detach().clone() for p in shared.actor.parameters()]
    critic_before = [p.detach().clone() for p in shared.critic.parameters()]
    locked_update(shared, states, actions, returns, hp, update_actor=False)
    assert all(torch.equal(a, b) for a, b in zip(shared.actor.parameters(), frozen))
    assert not all(torch.equal(a, b) for a, b in zip(shared.critic.parameters(), critic_before))


def test_the_baseline_bootstraps_at_truncation_and_not_at_a_terminal_state():
    hp = get_hyperparameters(warmup_steps=1, batch_size=4)
    agent = DDPG("reacher/PlanarReacher-v0", hp, seed=0)
    generator = torch.Generator().manual_seed(1)
    states, next_states = torch.rand(4, 4, generator=generator), torch.rand(4, 4, generator=generator)
    actions, rewards = torch.rand(4, 2, generator=generator) * 2 - 1, torch.tensor([0.3, -0.1, 0.7, 0.2])
    terminals = torch.tensor([0.0, 1.0, 0.0, 1.0])
    with torch.no_grad():
        agent.critic_target.output.bias.fill_(2.0)  # a bootstrap far from zero, so that it shows
        bootstrap = agent.critic_target(next_states, agent.actor_target(next_states))
        q = agent.critic(states, actions)
        penalty = hp.critic_l2 * agent.critic.output.weight.pow(2).sum()
    targets = rewards + hp.gamma * torch.tensor([1.0, 0.0, 1.0, 0.0]) * bootstrap
    critic_loss, _ = agent.update(states, actions, rewards, next_states, terminals)
    assert float(critic_loss) == pytest.approx(float(((targets - q) ** 2).mean() + penalty), rel=1e-5)

    # in training, the memory marks reaching the target as terminal and the step limit not
    agent = DDPG("reacher/PlanarReacher-v0", get_hyperparameters(max_episode_steps=200, warmup_steps=10_000), seed=0)
    with torch.no_grad():
        agent.actor.output.bias.copy_(torch.tensor([3.0, 0.42]))  # μ ≈ (1, 0.4): a sweep that hits some targets
    records = agent.learn(6000, progress=False)
    terminal = agent.memory.rows[: agent.memory.size, -1]
    successes = sum(row[1] for row in records)
    assert len(records) >= 30 and 0 < successes < len(records)
    assert int(terminal.sum()) == successes


def test_a_linear_actor_is_clipped_where_it_acts_and_stored_unclipped_when_asked():
    hp = get_hyperparameters(actor_output="linear", stored_action="unclipped", warmup_steps=10_000)
    agent = DDPG("reacher/PlanarReacher-v0", hp, seed=0)
    with torch.no_grad():
        agent.actor.output.bias.fill_(3.0)  # μ(s) ≈ (3, 3): beyond the action square
    performed, stored = agent.act(np.zeros(4, dtype=np.float32))
    assert np.all(performed == 1.0) and np.all(stored > 2.0)
    agent.learn(50, progress=False)
    actions = agent.memory.rows[: agent.memory.size, 4:6]
    assert actions.min() > 2.0  # what the memory holds is the unclipped action
    assert get_hyperparameters(stored_action="clipped").stored_action == "clipped"
    with pytest.raises(ValueError, match="stored_action='both'; expected one of"):
        get_hyperparameters(stored_action="both")


def test_the_diagnostics_tell_a_corner_from_a_reach_and_a_knowing_critic_from_a_blind_one():
    from reacher.learning.algorithms.diagnostics import (actor_saturation, critic_sign_agreement, probe_states,
                                                         reward_gradient)
    from reacher.learning.networks import Actor, Critic

    torch.manual_seed(0)
    states = probe_states(500)
    corner = Actor(4, 2)
    with torch.no_grad():
        corner.output.bias.fill_(8.0)  # μ(s) = tanh(8) ≈ (1, 1) everywhere
    saturation = actor_saturation(corner, states)
    assert saturation["at_corner"] and saturation["corner"] == [1.0, 1.0] and saturation["corner_share"] == 1.0
    assert not actor_saturation(Actor(4, 2), states)["at_corner"]  # a fresh actor: μ ≈ 0

    class RewardCritic(torch.nn.Module):
        """Q(s, a) = r(s, a) + c: knows exactly which way each joint should turn."""

        def forward(self, s, a):
            from reacher.envs.kinematics import MAX_DISTANCE_CHANGE, STEP_ANGLE, gripper_distance
            from reacher.envs.task import reach_reward
            angles, target = s[:, :2] * torch.pi, s[:, 2:]
            return reach_reward(gripper_distance(angles, target), gripper_distance(angles + a * STEP_ANGLE, target),
                                MAX_DISTANCE_CHANGE) + 3.0

    actor = Actor(4, 2)
    assert critic_sign_agreement(RewardCritic(), actor, states) == 1.0
    flipped = critic_sign_agreement(lambda s, a: -RewardCritic()(s, a), actor, states)
    assert flipped == 0.0
    assert 0.4 < critic_sign_agreement(Critic(4, 2), actor, states) < 0.6  # an untrained critic: chance
    # the analytic gradient: a small step along it raises the one-step reward
    actions = torch.zeros(len(states), 2)
    step = 1e-3 * torch.sign(reward_gradient(states, actions))
    assert (RewardCritic()(states, step) > RewardCritic()(states, actions)).float().mean() > 0.99
