"""Numbers we compare against: the thesis' tables and the calibration of docs/design.md §6.

The thesis' figures are lost, its tables survive (docs/design.md §4). Section 6 of the design
notes adds what a throwaway prototype of the same environment measured on a 2-core machine; it is
a sanity check, not a target.
"""

from __future__ import annotations

import pandas as pd

PROTOTYPE_REFERENCE_POLICIES = pd.DataFrame(
    [
        ("uniformly random", "9–11 %", "931–939"),
        ("best constant action", "90 % with (1, 0.37)", "≈ 400–500"),
        ("Jacobian controller", "100 %", "58"),
    ],
    columns=["policy", "prototype success (design notes §6)", "prototype mean steps (design notes §6)"],
)

PHYSICAL_STATES = pd.DataFrame(
    [
        ("inverse model", 98.20, 1.28, 100.00, 97.20, "3 models × 5 tests × 100 episodes"),
        ("DDPG baseline", 49.40, 45.49, 100.00, 0.00, "15 runs × 1.6 M steps, 100 test episodes"),
        ("distributed DDPG", 68.60, 12.53, 86.00, 46.00, "15 runs × 1.6 M steps, 16 workers, 100 test episodes"),
        ("asynchronous DDPG", 74.67, 22.30, 96.00, 9.00, "15 runs × 1.6 M steps, 16 workers, 100 test episodes"),
        ("inverse model, Dart", 99.00, 0.28, None, None, "1 model × 3 tests × 500 episodes"),
    ],
    columns=["experiment", "mean", "SD", "max", "min", "protocol"],
)
"""tab:experimentsPhysicalStates (success rates in %), with the Dart score of the text of 6.1."""

ASYNC_SPEEDUP = 5.0
"""Thesis 6.1: "the training of our asynchronous DDPG implementation is more than five times
faster than the DDPG baseline" (16 workers; the machine is not stated)."""

HYBRID_RAW_SCORES: dict[tuple[str, str], list[int]] = {
    ("internal model", "yes"): [73, 65, 62, 52, 48, 2],
    ("internal model", "no"): [63, 61, 55, 2, 1, 1],
    ("autoencoder w. physical states", "yes"): [62, 59, 34, 28, 1, 0],
    ("autoencoder w. physical states", "no"): [90, 3, 2, 2, 0, 0],
    ("autoencoder w. physical states", "yes (mean removal)"): [89, 85, 82, 56, 1, 0],
    ("forward model w. physical states", "yes"): [60, 60, 52, 0, 0, 0],
    ("forward model w. physical states", "no"): [82, 50, 23, 1, 0, 0],
}
"""tab:rawScoresHybrid (success in % of each of the 6 runs per row: 2 pretrainings × 3 DDPG runs,
100 test episodes each), keyed by tab:experimentsHybrid's (experiment, background enabled); the
thesis prints only their max in tab:experimentsHybrid."""


def hybrid_thesis_table() -> pd.DataFrame:
    """tab:experimentsHybrid with the thesis' max and, computed from its six raw scores per row,
    the mean, SD (n − 1) and min that it did not print; ``experiment`` is our row's label
    ("<experiment>, background <enabled>"), ``protocol`` the thesis' (:data:`PRETRAINED_PROTOCOL`)."""
    rows = []
    for (experiment, background), raw in HYBRID_RAW_SCORES.items():
        scores = pd.Series(raw, dtype=float)
        rows.append({"experiment": f"{experiment}, background {background}", "background": background,
                     "max": scores.max(), "mean": scores.mean(), "SD": scores.std(ddof=1), "min": scores.min(),
                     "raw": ", ".join(map(str, raw)), "protocol": PRETRAINED_PROTOCOL})
    return pd.DataFrame(rows)


PUBLISHED_MUJOCO_REACHER = pd.DataFrame(
    [
        ("DDPG (Fujimoto et al. 2018, TD3 paper, 'our DDPG')", "Reacher-v1", "1 000 000", -6.51, None),
        ("TD3 (Fujimoto et al. 2018)", "Reacher-v1", "1 000 000", -3.60, None),
        ("DDPG (Tianshou benchmark)", "Reacher-v2", "1 000 000", -3.3, 0.3),
    ],
    columns=["source", "environment", "steps", "return", "±"],
)
"""Published returns on Gymnasium's (formerly Gym's) MuJoCo reacher, the external check of our
DDPG baseline (not in the thesis, which avoided MuJoCo as proprietary software): the mean return
of test episodes (50 steps each) after 1 M training steps. v1, v2 and v5 share the task and reward."""

PIXELS_RAW_SCORES: dict[str, list[int]] = {
    "full autoencoder": [25, 12, 8, 5, 3, 2],
    "end-to-end asynchronous DDPG": [87],
}
"""Thesis 6.3: tab:rawScoresPixels (the full autoencoder, 2 pretrainings × 3 DDPG runs, 100 test
episodes each) and the one end-to-end run of the asynchronous variant (500 test episodes)."""


def pixels_thesis_table() -> pd.DataFrame:
    """tab:rawScoresPixels' row (the full autoencoder) with its max and, computed from its raw
    scores, the mean, SD (n − 1) and min, and the thesis' protocol."""
    raw = PIXELS_RAW_SCORES["full autoencoder"]
    scores = pd.Series(raw, dtype=float)
    return pd.DataFrame([{"experiment": "full autoencoder", "max": scores.max(), "mean": scores.mean(),
                          "SD": scores.std(ddof=1), "min": scores.min(), "raw": ", ".join(map(str, raw)),
                          "protocol": PRETRAINED_PROTOCOL}])


PRETRAININGS = 2
"""Thesis 6.2 and 6.3: pretrainings of each state model ("pretrained two times")."""
PRETRAINING_BATCHES = 100_000
"""Thesis 6.2 and 6.3: batches of each pretraining."""
RL_RUNS_PER_MODEL = 3
"""Thesis 6.2 and 6.3: DDPG runs on each pretrained model."""
TEST_EPISODES = 100
"""Test episodes of each run (6.1–6.3), the end-to-end run apart."""
ENDTOEND_TEST_EPISODES = 500
"""Thesis 6.3: test episodes of its one end-to-end run."""


MEMORY_EPISODES = 1000
"""Thesis 6.2 and 6.3: episodes of random actions in the memory a state model is pretrained on."""
PRETRAINED_PROTOCOL = (f"{PRETRAININGS} pretrainings of {PRETRAINING_BATCHES:,} batches (memory of {MEMORY_EPISODES} "
                       f"episodes) × {RL_RUNS_PER_MODEL} DDPG runs (steps not stated), {TEST_EPISODES} test episodes")
"""The protocol of each row of thesis 6.2 and of 6.3's pretrained models, in our tables' words."""
ENDTOEND_PROTOCOL = f"1 run (steps not stated), {ENDTOEND_TEST_EPISODES} test episodes"
"""Thesis 6.3's end-to-end protocol."""


def endtoend_thesis_table() -> pd.DataFrame:
    """Thesis 6.3's end-to-end row: the one asynchronous run's success in % (mean and max alike)."""
    (score,) = PIXELS_RAW_SCORES["end-to-end asynchronous DDPG"]
    return pd.DataFrame([{"experiment": "end-to-end asynchronous DDPG", "mean": float(score), "max": float(score),
                          "protocol": ENDTOEND_PROTOCOL}])
