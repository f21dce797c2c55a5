"""Calibration of the learning tests: a variant's test success and mean steps at several step counts.

    .venv/bin/python bench/learning_margin.py async_ddpg --workers 4 --steps 10000 25000 --seeds 0 1 2

Trains each seed once, resuming from a checkpoint at each listed step count, and evaluates the
deterministic policy on the 200 episodes that ``tests/test_learning.py`` uses (seed 10 000), beside
the uniformly random policy. Resuming cuts an episode at each listed count, so a baseline run
evaluated at several counts is not the test's single run: calibrate the test's own budget alone.
In the process schedule the parallel variants' workers interleave as the scheduler likes, so what
shares the cores changes their runs: calibrate on an idle machine and under load. In the lockstep
schedule a seed's run is the same whatever the load (on one torch thread).
"""

import argparse
import tempfile
import time
from pathlib import Path

import torch

from reacher.learning.evaluation import evaluate_policy
from reacher.learning.policies import RandomPolicy
from reacher.learning.training import evaluate_actor, train

EPISODES, SEED = 200, 10_000

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("algorithm", choices=["ddpg", "distributed_ddpg", "async_ddpg"])
    parser.add_argument("--workers", type=int, default=None, help="workers of a parallel variant")
    parser.add_argument("--steps", type=int, nargs="+", default=[10_000, 25_000], help="step counts to evaluate at")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--schedule", choices=["processes", "lockstep"], default="processes",
                        help="the parallel variants' schedule (lockstep: reproducible, whatever the load)")
    args = parser.parse_args()
    torch.set_num_threads(1)  # as the experiment runner: two calibrations side by side must not fight over threads
    overrides = {"workers": args.workers} if args.workers else {}
    if args.algorithm != "ddpg":
        overrides["schedule"] = args.schedule
    random_policy = evaluate_policy(RandomPolicy(0), episodes=EPISODES, seed=SEED)
    print(f"random policy: {random_policy.success_rate:.3f} / {random_policy.mean_steps:.0f} steps")
    for seed in args.seeds:
        checkpoint, started, cells = Path(tempfile.mkdtemp()) / "run.pt", time.monotonic(), []
        for steps in sorted(args.steps):
            result = train(args.algorithm, steps=steps, seed=seed, progress=False, checkpoint=checkpoint, device="cpu",
                           **overrides)
            learned = evaluate_actor(result.actor, episodes=EPISODES, seed=SEED)
            cells.append(f"{steps // 1000}k: {learned.success_rate:.3f} / {learned.mean_steps:.0f}")
        print(f"{args.algorithm} seed {seed}: " + ", ".join(cells) + f"  ({time.monotonic() - started:.0f} s)",
              flush=True)
