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
        return {"episodes": 200, "test_seed": seed, "success_rate": result.success_rate,
                "mean_steps": result.mean_steps}

    assert matching_corner(test_of(ConstantPolicy((1.0, -1.0)))) == (1.0, -1.0)
    assert matching_corner(test_of(ConstantPolicy((-1.0, -1.0)))) == (-1.0, -1.0)
    # a near-corner action, the random policy and the Jacobian controller are no corner
    for policy in (ConstantPolicy((0.9, -1.0)), RandomPolicy(0), JacobianPolicy()):
        assert matching_corner(test_of(policy)) is None
    # the same corner on other episodes does not match
    moved = test_of(ConstantPolicy((1.0, 1.0)), seed=5000)  # episodes seeded 5000.., not 7..
    assert matching_corner({**moved, "test_seed": 7}) is None


def test_direct_reach_passes_a_closed_loop_reach_and_fails_every_spin():
    """The direct reach (reacher.learning.evaluation.direct_reach) on 100 seeded episodes: the
    Jacobian controller reaches all it counts, a controller at 80 % of its speed nearly all (a
    closed-loop reach that is slower), while the corners and the best constant action score 0 and a
    constant action it does not exclude, a random policy and an arm standing still stay far below.
    Deterministic: no false failures."""
    import numpy as np

    from reacher.learning.evaluation import CORNERS, direct_reach, episode_outcomes
    from reacher.learning.policies import ConstantPolicy, JacobianPolicy, RandomPolicy

    seed, episodes, best = 1_000_000, 100, (0.7, 1.0)
    constants = (*CORNERS, best)

    def test_of(policy) -> dict:
        steps, successes = episode_outcomes(policy, episodes, seed)
        return {"episodes": episodes, "test_seed": seed, "episode_steps": steps.tolist(),
                "episode_successes": successes.tolist()}

    jacobian = JacobianPolicy()
    rate, counted = direct_reach(test_of(jacobian), constants)
    assert rate == 1.0 and 20 <= counted < episodes  # some episodes a spin reaches as fast: not counted
    slower, _ = direct_reach(test_of(lambda observation: 0.8 * jacobian(observation)), constants)
    assert slower >= 0.9
    for action in (*CORNERS, best):
        assert direct_reach(test_of(ConstantPolicy(np.array(action, np.float32))), constants)[0] == 0.0
    for policy in (ConstantPolicy(np.array([1.0, 0.25], np.float32)), RandomPolicy(0), ConstantPolicy(np.zeros(2))):
        assert direct_reach(test_of(policy), constants)[0] < 0.3
    assert direct_reach({"episodes": episodes, "test_seed": seed, "success_rate": 1.0}) is None  # an older record
