"""Time to reach: each learner's training time and environment steps, on one core, until its
deterministic policy first reaches on the planar state reacher: direct reach ≥ 70 % and mean steps
≤ 150 on a fixed test set (100 episodes, seeds 1 000 000 + i), checked every ``--check`` steps.
The time is the training's CPU seconds in this one process on one torch thread: what it takes with
a core to itself, whatever else the machine runs (the wall clock is kept beside it); the checks'
own time is not counted, each stage's checkpoint load and save are. A learner that does not get
there within ``--cap`` CPU seconds says so and gives its best check. Rows are appended to ``--out``
as each (learner, seed) ends, each with the commit it ran at, so an interrupted benchmark goes on
where it stopped; a file measured on another machine (cores, platform, torch) is refused, since
its rows' ratios would mix machines. Notebook 03 draws the table and figure.

    .venv/bin/python bench/bench_time_to_reach.py --learners vectorised_ddpg ddpg --seeds 0 1 2 --cap 600

Staged training: each check trains on from the last one's checkpoint. For the one-environment
learners (the baseline, SB3's) a stage's end cuts the episode in progress, so a staged run is
another trajectory than a straight one of the same seed (not a slower one).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from reacher import paths
from reacher.learning.evaluation import direct_reach, evaluate_policy
from reacher.learning.training import ActorPolicy, train
from reacher.profiles import VECTOR_LEARNER

STATES = "reacher/PlanarReacher-v0"
REACH_DIRECT, REACH_STEPS = 0.70, 150.0
TEST_SEED, TEST_EPISODES = 1_000_000, 100

LEARNERS: dict[str, tuple[str, dict, int]] = {
    # name → (method, overrides, default check interval in steps)
    "ddpg": ("ddpg", {}, 50_000),
    "distributed_ddpg": ("distributed_ddpg", {"schedule": "lockstep"}, 50_000),
    "async_ddpg": ("async_ddpg", {"schedule": "lockstep"}, 50_000),
    "distributed_ddpg_replay": ("distributed_ddpg", {"schedule": "lockstep", "worker_replay": 100_000}, 25_000),
    "async_ddpg_replay": ("async_ddpg", {"schedule": "lockstep", "worker_replay": 100_000}, 25_000),
    "sb3_td3": ("sb3_td3", {}, 25_000),
    "sb3_sac": ("sb3_sac", {}, 25_000),
    "vectorised_ddpg": ("vectorised_ddpg", VECTOR_LEARNER, 32_000),
}


def check(policy) -> dict:
    """Success, mean steps and direct reach of ``policy`` on the fixed test set."""
    evaluation = evaluate_policy(policy, STATES, episodes=TEST_EPISODES, seed=TEST_SEED)
    order = np.argsort(evaluation.env_index, kind="stable")
    test = {"episodes": evaluation.episodes, "test_seed": TEST_SEED,
            "episode_steps": [int(n) for n in np.asarray(evaluation.lengths)[order]],
            "episode_successes": [bool(x) for x in np.asarray(evaluation.successes)[order]]}
    reach = direct_reach(test)
    return {"success_rate": evaluation.success_rate, "mean_steps": evaluation.mean_steps,
            "direct_reach": None if reach is None else reach[0]}


def stage(learner: str, seed: int, steps: int, checkpoint: Path, changes: dict) -> tuple[object, float, float]:
    """Train ``learner`` (its values with ``changes``) on to ``steps`` from its checkpoint: (its
    deterministic policy, the stage's CPU seconds, the training's wall seconds so far)."""
    method, overrides, _ = LEARNERS[learner]
    overrides = {**overrides, **changes}
    started = time.process_time()
    if method.startswith("sb3_"):
        from reacher.learning.sb3_baseline import train_sb3

        model, _, wall_time = train_sb3(method, STATES, steps, seed, checkpoint, False, "cpu", 1000)
        return ((lambda observation: model.predict(observation, deterministic=True)[0]), time.process_time() - started,
                wall_time)
    if LEARNERS[learner][0] in ("distributed_ddpg", "async_ddpg") and overrides.get("schedule") != "lockstep":
        raise ValueError(f"{learner}: only the lockstep schedule runs in this process, where its CPU time is counted")
    result = train(method, STATES, steps=steps, seed=seed, device="cpu", checkpoint=checkpoint, progress=False,
                   **overrides)
    return ActorPolicy(result.actor), time.process_time() - started, result.wall_time


def time_to_reach(learner: str, seed: int, cap: float, every: int, scratch: Path, changes: dict | None = None) -> dict:
    """Train in stages of ``every`` steps until the check passes or ``cap`` seconds of training are spent."""
    changes = changes or {}
    checkpoint = scratch / f"{learner}-{seed}-{abs(hash(json.dumps(changes, sort_keys=True)))}.pt"
    checks, steps, cpu = [], 0, 0.0
    while True:
        steps += every
        policy, stage_cpu, wall_time = stage(learner, seed, steps, checkpoint, changes)
        cpu += stage_cpu
        result = {"steps": steps, "training_cpu_seconds": cpu, "training_wall_seconds": wall_time, **check(policy)}
        checks.append(result)
        print(f"{learner} seed {seed}: {steps} steps, {cpu:.0f} CPU s ({wall_time:.0f} s wall): success "
              f"{result['success_rate']:.2f}, mean steps {result['mean_steps']:.0f}, "
              f"direct reach {result['direct_reach']}",
              flush=True)
        reached = (result["direct_reach"] or 0.0) >= REACH_DIRECT and result["mean_steps"] <= REACH_STEPS
        if reached or cpu >= cap:
            best = min(checks, key=lambda c: c["mean_steps"])
            return {"learner": learner, "seed": seed, "changes": changes, "reached": reached,
                    "seconds": cpu if reached else None, "steps": steps if reached else None,
                    "cap_seconds": cap, "best": best, "checks": checks}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--learners", nargs="+", default=list(LEARNERS), choices=list(LEARNERS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--cap", type=float, default=600.0, help="CPU seconds of training before a learner gives up")
    parser.add_argument("--check", type=int, default=None, help="steps between checks (default: per learner)")
    parser.add_argument("--set", action="append", default=[], metavar='NAME=JSON',
                        help="change one of the learners' hyperparameters, e.g. --set num_envs=128 (a scaling run)")
    parser.add_argument("--out", type=Path, default=paths.results_dir("quick") / "time_to_reach.json")
    args = parser.parse_args()
    torch.set_num_threads(1)  # one core, as the table says
    changes = {name: json.loads(value) for name, value in (setting.split("=", 1) for setting in args.set)}
    saved = json.loads(args.out.read_text()) if args.out.exists() else {"rows": []}
    rows = saved["rows"]
    done = {(row["learner"], row["seed"], json.dumps(row.get("changes", {}), sort_keys=True)) for row in rows}
    # the table's ratios hold only between rows measured on one machine; each row names its own commit
    machine = {"cpu_count": os.cpu_count(), "platform": platform.platform(), "processor": platform.processor(),
               "torch": torch.__version__}
    if "machine" in saved:
        differs = {key: (saved["machine"].get(key), value) for key, value in machine.items()
                   if saved["machine"].get(key) != value}
        if differs:
            raise SystemExit(f"{args.out} was measured on another machine ({differs}: file's, this one's); "
                             f"pass another --out to start a benchmark here")
        # files written before rows named their commits kept one commit here, the latest invocation's
        machine = {key: value for key, value in saved["machine"].items() if key != "git_commit"}
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=paths.ROOT, capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory() as scratch:
        for learner in args.learners:
            for seed in args.seeds:
                if (learner, seed, json.dumps(changes, sort_keys=True)) in done:
                    continue
                started = time.time()
                row = time_to_reach(learner, seed, args.cap, args.check or LEARNERS[learner][2], Path(scratch), changes)
                rows.append({**row, "wall_seconds": time.time() - started, "git_commit": commit})
                paths.write_atomic(args.out, json.dumps({"machine": machine, "criterion": {
                    "direct_reach": REACH_DIRECT, "mean_steps": REACH_STEPS, "test_episodes": TEST_EPISODES,
                    "test_seed": TEST_SEED}, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
