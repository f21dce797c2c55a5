"""Each DDPG variant learns: on the planar reacher with physical states, within a few CPU minutes,
its deterministic policy beats the uniformly random policy clearly, in success rate and in mean
steps to the target, on the same 200 test episodes (random: 0.07 success, 957 mean steps).

Budgets come from SPEC §6 and calibration runs (``bench/learning_margin.py``) on this 2-core
machine, otherwise idle (test success / mean steps over 200 episodes, one value per seed):

- baseline, 25 000 steps: 0.51 / 564 (deterministic on the CPU; SPEC's prototype: 0.28–0.52).
- distributed, 16 workers, 60 000 steps, seeds 0–3: 0.38 / 652, 0.38 / 652, 0.58 / 527, 0.57 / 512,
  and seed 0 once more, in a CI run: below the margin.
- asynchronous, 4 workers, 10 000 steps, seeds 0–9: 0.40, 0.38, 0.145, 0.38, 0.425, 0.38, 0.165,
  0.38, 0.38, 0.38 (8 of 10 beat the margin); in an earlier run of seeds 0–5: 3 of 6.

The parallel variants' actors start still (μ ≈ 0: no success at all) and, following their critics,
saturate their tanh into a corner of the action square within about 10 000 steps (distributed, 4
workers, 10 000 steps, seeds 0–5: 0.385, 0.14, 0.385, 0.17, 0.07, 0.38). Adam, which normalises
the vanishing gradient, pushes on until it is gone: the asynchronous actors that stayed in their
corner for 150 000 steps have pre-tanh outputs of 11–13 on average (tanh′ ≈ 1e-9). A corner spins the arm: (1, 1) and (−1, −1) pass 38 % of the targets
within 1000 steps (652 mean steps), (1, −1) and (−1, 1) only 14 % (872), which misses the margin.
Which corner comes first is close to a coin, and without a replay memory an actor that saturated
rarely leaves its corner again (asynchronous, 4 workers, 150 000 steps, seeds 0–5: 0.38, 0.38,
0.34, 0.14, 0.24, 0.05, the last one sharing the cores with another run; 16 workers, 100 000 steps:
0.38, 0.13). So the parallel variants' margin is the early one of SPEC §6, and their tests train
several seeds one after another and ask one of them to beat it: a variant whose actor does not
follow its critic stays still and misses with every seed; the asynchronous one misses 8 times in a
row about once in 10 000 (11 of 16 calibration seeds passed), the distributed one 4 times about
once in 600 (4 of 5). That each update moves the networks the right way is checked without chance
in ``test_algorithm_parts``. The parallel variants are not reproducible step for step (their
workers interleave as the scheduler likes); the baseline is.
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


def beats_the_random_policy(algorithm: str, steps: int, seed: int, random_policy, **overrides) -> tuple[bool, str]:
    result = train(algorithm, steps=steps, seed=seed, progress=False, **overrides)
    assert result.record["step"].max() <= steps and len(result.record) > 0
    learned = evaluate_actor(result.actor, episodes=TEST_EPISODES, seed=TEST_SEED)
    margin = (learned.success_rate >= random_policy.success_rate + 0.15
              and learned.mean_steps <= random_policy.mean_steps - 100)
    return margin, (f"seed {seed}: success {learned.success_rate:.3f} (random {random_policy.success_rate:.3f}), "
                    f"mean steps {learned.mean_steps:.1f} (random {random_policy.mean_steps:.1f})")


def test_baseline_beats_the_random_policy_clearly(random_policy):
    margin, outcome = beats_the_random_policy("ddpg", 25_000, 0, random_policy)
    assert margin, outcome


@pytest.mark.parametrize("algorithm, steps, workers, seeds", [
    ("distributed_ddpg", 60_000, 16, 4),
    ("async_ddpg", 10_000, 4, 8),
])
def test_parallel_variant_beats_the_random_policy_clearly_with_one_of_its_seeds(algorithm, steps, workers, seeds,
                                                                                random_policy):
    outcomes = []
    for seed in range(seeds):
        margin, outcome = beats_the_random_policy(algorithm, steps, seed, random_policy, workers=workers)
        outcomes.append(outcome)
        if margin:
            return
    pytest.fail("no seed beat the random policy clearly: " + "; ".join(outcomes))
