"""What notebook 01 measures of the environments: the fast renderer against matplotlib on the same
states, and the reference policies (uniformly random, the best constant action, the Jacobian
controller) on the planar and the Dart reacher. Their figures and the prototype's numbers beside
them are :mod:`reacher.reporting.environments`'."""

from __future__ import annotations

import numpy as np
import pandas as pd

from reacher.envs.kinematics import sample_starts
from reacher.envs.planar_rendering import FastRenderer, MatplotlibRenderer
from reacher.learning.evaluation import best_constant_action, evaluate_policy
from reacher.learning.policies import ConstantPolicy, JacobianPolicy, RandomPolicy
from reacher.profiles import Profile


def renderer_agreement(states: int, seed: int, size: int = 64) -> tuple[pd.DataFrame, np.ndarray, np.ndarray]:
    """Both renderers on ``states`` random states (seeded ``[seed, 200, i]``), without and with the
    background noise: each frame thresholded at half intensity and compared as a foreground mask
    (IoU, min and mean), and the mean grey-level difference. Returns the table and the noisy frames
    of both renderers (matplotlib's, the fast one's)."""
    angles, target = sample_starts([np.random.default_rng([seed, 200, i]) for i in range(states)])
    rows = []
    for noise in (False, True):
        reference = MatplotlibRenderer(size, noise).render(angles, target)
        fast = FastRenderer(size, noise).render(angles, target)
        a, b = reference > 127, fast > 127
        iou = (a & b).sum(axis=(1, 2)) / np.maximum((a | b).sum(axis=(1, 2)), 1)
        rows.append({"background noise": noise, "states": len(iou), "IoU min": iou.min(), "IoU mean": iou.mean(),
                     "mean |difference| (grey levels)": np.abs(reference.astype(int) - fast).mean()})
    return pd.DataFrame(rows), reference, fast


def reference_policies(profile: Profile) -> tuple[pd.DataFrame, np.ndarray, pd.DataFrame]:
    """The three reference policies on the planar reacher (``profile.reference_episodes`` episodes
    seeded from ``profile.seed``); the best constant action is the winner of a grid search on other
    seeds. Returns the table, the best action and the grid (success rate and mean steps of every
    constant action searched)."""
    best, grid = best_constant_action(profile.constant_action_grid, profile.constant_action_episodes,
                                      seed=profile.seed + 10_000)
    policies = {
        "uniformly random": (RandomPolicy(profile.seed), "U[-1, 1]²"),
        "best constant action": (ConstantPolicy(best), f"({best[0]:.2f}, {best[1]:.2f})"),
        "Jacobian controller": (JacobianPolicy(), "damped least squares"),
    }
    rows = []
    for name, (policy, action) in policies.items():
        result = evaluate_policy(policy, "reacher/PlanarReacher-v0", episodes=profile.reference_episodes,
                                 seed=profile.seed)
        rows.append({"policy": name, "action": action, "episodes": result.episodes,
                     "success rate": result.success_rate, "mean steps": result.mean_steps})
    return pd.DataFrame(rows), best, grid


def dart_references(profile: Profile) -> pd.DataFrame:
    """The Dart reacher's references (the thesis reports none): the uniformly random policy and the
    constant action (0.3, 0.1), ``profile.dart_reference_episodes`` episodes seeded from ``profile.seed``."""
    rows = []
    for name, policy in {"uniformly random": RandomPolicy(profile.seed),
                         "constant (0.3, 0.1)": ConstantPolicy(np.array([0.3, 0.1]))}.items():
        result = evaluate_policy(policy, "reacher/DartReacher-v0", episodes=profile.dart_reference_episodes,
                                 seed=profile.seed)
        rows.append({"policy": name, "episodes": result.episodes, "success rate": result.success_rate,
                     "mean steps": result.mean_steps})
    return pd.DataFrame(rows)
