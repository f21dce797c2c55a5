"""How long the parallel variants' worker processes and the experiment runner's pool take to
start: ``spawn`` against the fork server of :func:`reacher.learning.algorithms.workers.worker_context`.

    .venv/bin/python bench/bench_worker_start.py --workers 2 16 --rounds 3

Each round starts ``workers`` processes that import what a worker imports and report, and times
them from the first start to the last report (the processes' exits are not counted). A spawned
worker is a fresh interpreter that imports torch itself; the fork server imports it once, as
``worker_context()`` starts it (before the rounds), and forks every worker from itself. Then one
whole smoke run of the distributed variant in worker processes (1 500 steps, two workers) with each,
and ``run_experiments`` on a pool of two (a new pool each call, as in every notebook cell): two
reference runs (no training), then the baseline's smoke training and test (its first optimiser step
imports torch._dynamo, which the fork server preloads).
"""

import argparse
import os
import tempfile
import time

import torch.multiprocessing as mp

from reacher.learning.algorithms import workers as worker_module
from reacher.experiments import scheduler
from reacher.learning.training import train


def report_ready(queue) -> None:
    import reacher.learning.algorithms  # noqa: F401  (what a worker's function needs)

    queue.put(time.monotonic())


def start_round(context, workers: int) -> float:
    queue = context.Queue()
    started = time.monotonic()
    processes = [context.Process(target=report_ready, args=(queue,)) for _ in range(workers)]
    for process in processes:
        process.start()
    last = max(queue.get() for _ in processes)
    for process in processes:
        process.join()
    return last - started


def whole_run(context) -> float:
    worker_module.worker_context = lambda: context  # run_workers' context, for this run
    started = time.monotonic()
    train("distributed_ddpg", steps=1500, seed=0, workers=2, schedule="processes", progress=False, device="cpu")
    return time.monotonic() - started


def sweep(context, names: list[str]) -> float:
    scheduler.worker_context = lambda preload=(): context  # the runner's pool, for this sweep
    with tempfile.TemporaryDirectory() as output:
        os.environ["REACHER_OUTPUT"] = output
        started = time.monotonic()
        scheduler.run_experiments(names, "smoke", processes=2, progress=False)
        return time.monotonic() - started


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[2, 16])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    contexts = {"spawn": mp.get_context("spawn"), "forkserver": worker_module.worker_context(scheduler.POOL_PRELOAD)}
    for workers in args.workers:
        for name, context in contexts.items():
            times = [start_round(context, workers) for _ in range(args.rounds)]
            print(f"{workers:>2} workers, {name:>10}: " + ", ".join(f"{t:.2f}" for t in times) + " s", flush=True)
    for name, context in contexts.items():
        print(f"smoke run, 2 workers, {name:>10}: {whole_run(context):.1f} s", flush=True)
    for names in (["reference_random", "reference_jacobian"], ["training_ddpg"]):
        for name, context in contexts.items():
            times = [sweep(context, names) for _ in range(args.rounds)]
            print(f"run_experiments({names}), pool of 2, {name:>10}: " + ", ".join(f"{t:.1f}" for t in times) + " s",
                  flush=True)
