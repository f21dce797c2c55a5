"""The reference policies measured on the real planar reacher (docs/design.md §6 gives a prototype's figures)."""

import numpy as np

from reacher.learning.evaluation import best_constant_action, evaluate_policy, matching_corner
from reacher.learning.policies import ConstantPolicy, JacobianPolicy, RandomPolicy


def test_random_policy_rarely_succeeds():
    result = evaluate_policy(RandomPolicy(0), episodes=300, seed=0)
    assert result.episodes == 300
    assert 0.03 < result.success_rate < 0.2 and result.mean_steps > 880


def test_jacobian_controller_is_the_upper_bound():
    result = evaluate_policy(JacobianPolicy(), episodes=300, seed=0)
    assert result.success_rate == 1.0 and result.mean_steps < 90


def test_a_spinning_constant_action_succeeds_often_but_slowly():
    best, table = best_constant_action(grid=9, episodes=40, seed=1)
    assert len(table) == 81 and np.abs(best).max() == 1.0  # the winner spins one joint at full speed
    result = evaluate_policy(ConstantPolicy(best), episodes=300, seed=2)
    assert result.success_rate > 0.8 and result.mean_steps > 250
    standing_still = evaluate_policy(ConstantPolicy(np.zeros(2)), episodes=50, seed=2)
    assert standing_still.success_rate == 0.0 and standing_still.mean_steps == 1000


def test_evaluation_is_reproducible_and_each_env_plays_its_share():
    a = evaluate_policy(RandomPolicy(3), episodes=25, seed=4, num_envs=5)
    b = evaluate_policy(RandomPolicy(3), episodes=25, seed=4, num_envs=5)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    assert np.bincount(a.env_index).tolist() == [5] * 5


def test_a_corner_actor_is_recognised_by_its_scores_and_nothing_else_is():
    def test_of(policy, seed=7):
        result = evaluate_policy(policy, episodes=200, seed=seed)
        return {"episodes": 200, "test_seed": seed, "success_rate": result.success_rate, "mean_steps": result.mean_steps}

    assert matching_corner(test_of(ConstantPolicy((1.0, -1.0)))) == (1.0, -1.0)
    assert matching_corner(test_of(ConstantPolicy((-1.0, -1.0)))) == (-1.0, -1.0)
    # a near-corner action, the random policy and the Jacobian controller are no corner
    for policy in (ConstantPolicy((0.9, -1.0)), RandomPolicy(0), JacobianPolicy()):
        assert matching_corner(test_of(policy)) is None
    # the same corner on other episodes does not match
    moved = test_of(ConstantPolicy((1.0, 1.0)), seed=5000)  # episodes seeded 5000.., not 7..
    assert matching_corner({**moved, "test_seed": 7}) is None
