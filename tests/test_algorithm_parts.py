"""Unit tests of the pieces the DDPG variants are made of."""

import copy
import math

import numpy as np
import pytest
import torch

from reacher.learning.algorithms.async_ddpg import accumulate_gradients, n_step_returns
from reacher.learning.algorithms.ddpg import DDPG
from reacher.learning.exploration import OrnsteinUhlenbeckNoise
from reacher.learning.networks import FINAL_LAYER_INIT, Actor, Critic, soft_update
from reacher.profiles import Hyperparameters, get_hyperparameters
from reacher.learning.replay import ReplayBuffer


def test_n_step_returns_are_discounted_sums_bootstrapped_at_the_end():
    rewards = torch.tensor([1.0, 0.0, 2.0])
    returns = n_step_returns(rewards, bootstrap=10.0, gamma=0.5)
    # R_2 = 2 + 0.5·10 = 7, R_1 = 0 + 0.5·7 = 3.5, R_0 = 1 + 0.5·3.5 = 2.75
    np.testing.assert_allclose(returns.numpy(), [2.75, 3.5, 7.0])
    np.testing.assert_allclose(n_step_returns(rewards, 0.0, 0.97).numpy()[-1], 2.0)  # terminal: no bootstrap



def test_asynchronous_gradients_raise_the_actors_q_and_lower_the_critics_loss():
    """lst:asyncDDPGHogwild's dθ_Q and dθ_μ: a small step against them lowers Σ(R − Q)² + L2 and
    raises ΣQ(s, μ(s)) under the critic they were computed with; the actor's term leaves dθ_Q alone."""
    torch.manual_seed(0)
    hp = Hyperparameters()
    actor, critic = Actor(4, 2), Critic(4, 2)
    states, actions, returns = torch.rand(5, 4) * 2 - 1, torch.rand(5, 2) * 2 - 1, torch.randn(5)

    def critic_loss(network: Critic) -> torch.Tensor:
        return ((returns - network(states, actions)) ** 2).sum() + hp.critic_l2 * network.output.weight.pow(2).sum()

    expected_critic_gradients = torch.autograd.grad(critic_loss(critic), list(critic.parameters()))
    accumulate_gradients(actor, critic, states, actions, returns, hp)
    for parameter, expected in zip(critic.parameters(), expected_critic_gradients):
        torch.testing.assert_close(parameter.grad, expected)
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in actor.parameters())

    stepped_actor, stepped_critic = copy.deepcopy(actor), copy.deepcopy(critic)
    with torch.no_grad():
        for network, source in ((stepped_actor, actor), (stepped_critic, critic)):
            norm = torch.sqrt(sum(p.grad.pow(2).sum() for p in source.parameters()))
            for new, old in zip(network.parameters(), source.parameters()):
                new -= 1e-3 * old.grad / norm
        assert critic_loss(stepped_critic) < critic_loss(critic)
        assert critic(states, stepped_actor(states)).sum() > critic(states, actor(states)).sum()

def test_soft_update_moves_targets_by_tau():
    torch.manual_seed(0)
    source, target = Actor(4, 2), Actor(4, 2)
    before = [p.detach().clone() for p in target.parameters()]
    soft_update(target, source, 0.001)
    for new, old, src in zip(target.parameters(), before, source.parameters()):
        torch.testing.assert_close(new, 0.001 * src + 0.999 * old)
    soft_update(target, source, 1.0)
    for new, src in zip(target.parameters(), source.parameters()):
        torch.testing.assert_close(new, src)


def test_networks_have_the_chosen_shape_and_final_initialisation():
    actor, critic = Actor(4, 2), Critic(4, 2)
    assert [m.out_features for m in actor.modules() if isinstance(m, torch.nn.Linear)] == [400, 300, 2]
    assert critic.state_layer.out_features == 400 and critic.joint_layer.in_features == 402
    assert critic.output.weight.abs().max() <= FINAL_LAYER_INIT and actor.output.weight.abs().max() <= FINAL_LAYER_INIT
    out = actor(torch.randn(5, 4) * 100)
    assert out.shape == (5, 2) and out.abs().max() <= 1
    assert critic(torch.randn(5, 4), out).shape == (5,)


def test_critic_loss_carries_the_l2_term_on_its_output_weights_only():
    hp = get_hyperparameters(warmup_steps=1, batch_size=8)
    agent = DDPG("reacher/PlanarReacher-v0", hp, seed=0)
    states, actions = torch.randn(8, 4), torch.rand(8, 2) * 2 - 1
    rewards, terminals = torch.zeros(8), torch.ones(8)  # terminal: the target is the reward, 0
    with torch.no_grad():
        agent.critic.output.weight.fill_(0.5)
    q = agent.critic(states, actions).detach()
    penalty = hp.critic_l2 * float(agent.critic.output.weight.detach().pow(2).sum())
    critic_loss, _ = agent.update(states, actions, rewards, states, terminals)
    assert float(critic_loss) == pytest.approx(float(torch.mean(q ** 2)) + penalty, rel=1e-5)
    assert penalty == pytest.approx(0.02 * 300 * 0.25)


def test_ou_noise_has_its_stationary_statistics_and_resets():
    noise = OrnsteinUhlenbeckNoise(2, theta=0.15, sigma=0.3, dt=0.01, rng=np.random.default_rng(0))
    samples = np.array([noise.sample() for _ in range(300_000)])[50_000:]
    expected_sd = 0.3 / math.sqrt(2 * 0.15)  # σ/√(2θ) in the continuous limit
    assert abs(samples.mean()) < 0.1
    assert samples.std() == pytest.approx(expected_sd, rel=0.1)
    lag = int(1 / (0.15 * 0.01))  # one correlation time: autocorrelation e⁻¹
    correlation = np.corrcoef(samples[:-lag, 0], samples[lag:, 0])[0, 1]
    assert correlation == pytest.approx(math.exp(-1), abs=0.1)
    noise.reset()
    np.testing.assert_array_equal(noise.state, [0.0, 0.0])


def test_replay_buffer_is_a_ring_and_samples_what_it_holds():
    buffer = ReplayBuffer(3, 1, 1, generator=torch.Generator().manual_seed(0))
    for i in range(5):
        buffer.add([i], [0.0], float(i), [i + 1], i == 4)
    assert buffer.size == 3
    states, _, rewards, next_states, terminals = buffer.sample(100)
    assert set(rewards.tolist()) == {2.0, 3.0, 4.0}
    torch.testing.assert_close(next_states[:, 0], states[:, 0] + 1)
    assert terminals[rewards == 4.0].eq(1).all() and terminals[rewards != 4.0].eq(0).all()


def test_hyperparameters_are_the_thesis_and_overrides_are_checked():
    hp = Hyperparameters()
    assert (hp.tau, hp.actor_learning_rate, hp.critic_learning_rate, hp.gamma, hp.critic_l2, hp.max_episode_steps) == \
        (0.001, 1e-4, 1e-4, 0.97, 0.02, 1000)
    assert hp.exploration_scale(0) == 0.2 and hp.exploration_scale(15) == 1.0
    with pytest.raises(ValueError, match="unknown hyperparameter 'lr'"):
        get_hyperparameters(lr=0.1)
    assert get_hyperparameters(actor_hidden=[64, 64]).actor_hidden == (64, 64)
