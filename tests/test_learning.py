"""Each DDPG variant learns: on the planar reacher with physical states, within a few CPU minutes,
its deterministic policy beats the uniformly random policy clearly, in success rate and in mean
steps to the target, on the same 200 test episodes.

Budgets come from SPEC §6 and calibration runs on this 2-core machine (test success, mean steps):
the baseline at 25 000 steps 0.51, 564 (SPEC's prototype: 0.28–0.52, 520–740); the distributed
variant (16 workers) at 60 000 steps 0.38, 652; the asynchronous one (4 workers) at 150 000 steps
0.38, 652 (a saturated, spinning actor, the same one); random 0.07, 957. They sit, as SPEC §6 says, at the level of spinning policies this early: the margin
asked for is the early one.

The baseline is deterministic on the CPU, so its case runs in CI. The two parallel variants are
not (their workers interleave as the scheduler likes), and one calibration run each is not yet
evidence that the margin holds run after run (a 16-worker asynchronous run reached only 0.09 at
100 000 steps); they are marked ``slow`` and run with ``python3 dev.py test -m slow`` until
enough runs show their margin is safe for CI.
"""

import pytest

from reacher.evaluation import evaluate_policy
from reacher.policies import RandomPolicy
from reacher.training import evaluate_actor, train

pytestmark = pytest.mark.usefixtures("no_orphans")
TEST_EPISODES, TEST_SEED = 200, 10_000


@pytest.fixture(scope="module")
def random_policy():
    return evaluate_policy(RandomPolicy(0), episodes=TEST_EPISODES, seed=TEST_SEED)


@pytest.mark.parametrize("algorithm, steps, workers", [
    ("ddpg", 25_000, None),
    pytest.param("distributed_ddpg", 60_000, 16, marks=pytest.mark.slow),
    pytest.param("async_ddpg", 150_000, 4, marks=pytest.mark.slow),
])
def test_variant_beats_the_random_policy_clearly(algorithm, steps, workers, random_policy):
    result = train(algorithm, steps=steps, seed=0, progress=False, **({"workers": workers} if workers else {}))
    learned = evaluate_actor(result.actor, episodes=TEST_EPISODES, seed=TEST_SEED)
    assert learned.success_rate >= random_policy.success_rate + 0.15, (learned.success_rate, random_policy.success_rate)
    assert learned.mean_steps <= random_policy.mean_steps - 100, (learned.mean_steps, random_policy.mean_steps)
    assert result.record["step"].max() <= steps and len(result.record) > 0
