"""Testing a policy: success rate and mean steps to the target over a number of episodes."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Callable

import gymnasium as gym
import numpy as np
import pandas as pd

from reacher.learning.policies import ConstantPolicy
from reacher.registry import make_vec_env, register_environments

Policy = Callable[[Any], np.ndarray]


@dataclass(frozen=True)
class Evaluation:
    """Per-episode outcomes of a test. ``mean_steps`` counts a failed episode as its full length."""

    successes: np.ndarray
    lengths: np.ndarray
    env_index: np.ndarray
    returns: np.ndarray

    @property
    def episodes(self) -> int:
        return len(self.successes)

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.successes))

    @property
    def mean_steps(self) -> float:
        return float(np.mean(self.lengths))

    @property
    def mean_return(self) -> float:
        return float(np.mean(self.returns))


def evaluate_policy(policy: Policy, env_id: str = "reacher/PlanarReacher-v0", episodes: int = 100, seed: int = 0,
                    num_envs: int | None = None, **env_kwargs: Any) -> Evaluation:
    """Run ``episodes`` episodes of ``policy`` and record success and length of each.

    Environments with a batched form (the planar reacher) run every episode at once; others run
    ``num_envs`` (default 8) copies side by side, each playing its share of the episodes, so that
    short episodes are not over-counted. Sub-environment ``i`` is seeded ``seed + i``.
    """
    if not (isinstance(episodes, int) and episodes > 0):
        raise ValueError(f"episodes={episodes!r}; expected a positive int")
    register_environments()
    if gym.spec(env_id).vector_entry_point is not None:
        envs = make_vec_env(env_id, num_envs or episodes, **env_kwargs)
    else:
        envs = gym.make_vec(env_id, num_envs=min(num_envs or 8, episodes), vectorization_mode="sync",
                            vector_kwargs={"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP}, **env_kwargs)
    n = envs.num_envs
    quota = np.array([episodes // n + (i < episodes % n) for i in range(n)])
    finished = np.zeros(n, dtype=np.int64)
    steps = np.zeros(n, dtype=np.int64)
    gains = np.zeros(n, dtype=np.float64)
    successes, lengths, env_index, returns = [], [], [], []
    observation, _ = envs.reset(seed=seed)
    try:
        while (finished < quota).any():
            observation, reward, terminated, truncated, _ = envs.step(policy(observation))
            terminated, truncated = np.asarray(terminated), np.asarray(truncated)
            steps += 1
            gains += np.asarray(reward, dtype=np.float64)
            for i in np.flatnonzero(terminated | truncated):
                if finished[i] < quota[i]:
                    successes.append(bool(terminated[i]))
                    lengths.append(int(steps[i]))
                    env_index.append(int(i))
                    returns.append(float(gains[i]))
                    finished[i] += 1
                steps[i], gains[i] = 0, 0.0
    finally:
        envs.close()
    return Evaluation(np.array(successes), np.array(lengths), np.array(env_index), np.array(returns))


def best_constant_action(grid: int, episodes: int, seed: int = 0, **env_kwargs: Any) -> tuple[np.ndarray, pd.DataFrame]:
    """Grid search over constant actions in [-1, 1]²: all ``grid``² actions × ``episodes`` at once.

    Returns the best action (highest success rate, then fewest mean steps) and the whole table.
    """
    values = np.linspace(-1.0, 1.0, grid)
    actions = np.array([(a, b) for a in values for b in values], dtype=np.float32)
    per_env = np.repeat(actions, episodes, axis=0)
    result = evaluate_policy(ConstantPolicy(per_env), episodes=len(per_env), seed=seed, **env_kwargs)
    order = np.argsort(result.env_index)
    table = pd.DataFrame({
        "shoulder": per_env[:, 0], "elbow": per_env[:, 1],
        "success": result.successes[order], "steps": result.lengths[order],
    }).groupby(["shoulder", "elbow"], as_index=False).agg(success_rate=("success", "mean"),
                                                          mean_steps=("steps", "mean"))
    table = table.sort_values(["success_rate", "mean_steps"], ascending=[False, True], ignore_index=True)
    return table.loc[0, ["shoulder", "elbow"]].to_numpy(dtype=np.float32), table


CORNERS = ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))
"""The corners of the action square: an actor saturated into one is a constant action there."""


def matching_corner(test: dict[str, Any], env_id: str = "reacher/PlanarReacher-v0") -> tuple[float, float] | None:
    """The corner of the action square whose constant action scores exactly what ``test`` (a
    record's test: ``episodes``, ``test_seed``, ``success_rate``, ``mean_steps``) scored on the
    same episodes, or None. A match means the tested actor acted as that corner in every episode
    (equal success and mean steps over hundreds of episodes do not happen otherwise)."""
    for corner in CORNERS:
        steps, successes = reference_outcomes(test["episodes"], test["test_seed"], corner, env_id)
        if successes.mean() == test["success_rate"] and np.isclose(steps.mean(), test["mean_steps"]):
            return corner
    return None


REACH_FACTOR = 1.5
"""The direct reach's time limit on an episode, in multiples of the Jacobian controller's steps on
the same episode (calibrated in notebook 01, table directReachCalibration)."""


def episode_outcomes(policy: Policy, episodes: int, seed: int,
                     env_id: str = "reacher/PlanarReacher-v0") -> tuple[np.ndarray, np.ndarray]:
    """Each episode's steps and success, in the order of its seed (``seed``, ``seed + 1``, …): the
    order in which a record's test keeps ``episode_steps`` and ``episode_successes``."""
    evaluation = evaluate_policy(policy, env_id, episodes=episodes, seed=seed)
    order = np.argsort(evaluation.env_index, kind="stable")
    return evaluation.lengths[order], evaluation.successes[order]


@functools.lru_cache(maxsize=1024)
def reference_outcomes(episodes: int, seed: int, action: tuple[float, float] | None,
                       env_id: str = "reacher/PlanarReacher-v0") -> tuple[np.ndarray, np.ndarray]:
    """:func:`episode_outcomes` of the Jacobian controller (``action`` None) or of a constant action,
    computed once per test episode set (callers must not modify the arrays)."""
    from reacher.learning.policies import JacobianPolicy

    policy = JacobianPolicy() if action is None else ConstantPolicy(np.asarray(action, dtype=np.float32))
    return episode_outcomes(policy, episodes, seed, env_id)


def spin_reached(episodes: int, seed: int, constants: tuple[tuple[float, float], ...], factor: float = REACH_FACTOR,
                 env_id: str = "reacher/PlanarReacher-v0") -> tuple[np.ndarray, np.ndarray]:
    """For the test episodes ``seed``, ``seed + 1``, …: the Jacobian controller's steps on each, and
    which of them some constant action of ``constants`` reaches within ``factor`` times those steps."""
    jacobian, _ = reference_outcomes(episodes, seed, None, env_id)
    reached = np.zeros(episodes, dtype=bool)
    for action in constants:
        steps, successes = reference_outcomes(episodes, seed, tuple(action), env_id)
        reached |= successes & (steps <= factor * jacobian)
    return jacobian, reached


def direct_reach(test: dict[str, Any], constants: tuple[tuple[float, float], ...] = CORNERS,
                 factor: float = REACH_FACTOR, env_id: str = "reacher/PlanarReacher-v0") -> tuple[float, int] | None:
    """The success measure a spinning arm cannot pass: the share of the test's episodes reached within
    ``factor`` times the Jacobian controller's steps on the same episode, counted on the episodes
    that no constant action of ``constants`` (the corners, and the best constant action where the
    caller adds it) reaches as fast; with the number of episodes counted. None where the record's
    test does not keep each episode's steps (``episode_steps``), or where every episode is one a
    constant action reaches."""
    if "episode_steps" not in test:
        return None
    jacobian, spun = spin_reached(test["episodes"], test["test_seed"], tuple(map(tuple, constants)), factor, env_id)
    steps, successes = np.asarray(test["episode_steps"]), np.asarray(test["episode_successes"], dtype=bool)
    counted = ~spun
    if not counted.any():
        return None
    return float(np.mean((successes & (steps <= factor * jacobian))[counted])), int(counted.sum())


def direct_reach_calibration(seeds: list[int], episodes: int, best: tuple[float, float], grid: int = 9,
                             factors: tuple[float, ...] = (REACH_FACTOR, 2.0, 3.0)) -> pd.DataFrame:
    """The direct reach of the reference policies on the test episodes of ``seeds``, under each time
    factor, with the plain success rate beside: the Jacobian controller, the uniformly random
    policy, the best constant action ``best``, every corner (these two excluded by construction),
    and the best of a ``grid``² grid of constant actions (not excluded: what a constant action can
    score on the measure)."""
    from reacher.learning.policies import RandomPolicy

    constants = (*CORNERS, tuple(best))
    values = np.linspace(-1.0, 1.0, grid)
    actions = {"Jacobian controller": None, "uniformly random": "random",
               f"best constant action ({best[0]:.2f}, {best[1]:.2f})": tuple(best),
               **{f"corner ({a:+.0f}, {b:+.0f})": (a, b) for a, b in CORNERS}}
    outcomes = {name: [episode_outcomes(RandomPolicy(seed), episodes, seed) if action == "random"
                       else reference_outcomes(episodes, seed, action) for seed in seeds]
                for name, action in actions.items()}
    grid_outcomes = {(a, b): [reference_outcomes(episodes, seed, (float(a), float(b))) for seed in seeds]
                     for a in values for b in values}
    rows = []
    for factor in factors:
        spun_sets = [spin_reached(episodes, seed, constants, factor) for seed in seeds]

        def scored(results: list[tuple[np.ndarray, np.ndarray]], factor: float = factor,
                   spun_sets: list = spun_sets) -> dict[str, float]:
            hits = sum(int((s & (n <= factor * jacobian))[~spun].sum())
                       for (n, s), (jacobian, spun) in zip(results, spun_sets))
            counted = sum(int((~spun).sum()) for _, spun in spun_sets)
            return {"success rate": float(np.mean([s.mean() for _, s in results])), "direct reach": hits / counted,
                    "episodes counted": counted, "episodes": episodes * len(seeds)}

        rows += [{"factor": factor, "policy": name, **scored(results)} for name, results in outcomes.items()]
        action, results = max(grid_outcomes.items(), key=lambda item: scored(item[1])["direct reach"])
        rows.append({"factor": factor, **scored(results),
                     "policy": f"best of {grid}² constant actions on it ({action[0]:+.2f}, {action[1]:+.2f})"})
    return pd.DataFrame(rows)


__all__ = ["CORNERS", "REACH_FACTOR", "Evaluation", "best_constant_action", "direct_reach", "direct_reach_calibration",
           "episode_outcomes", "evaluate_policy", "matching_corner", "reference_outcomes", "spin_reached"]

