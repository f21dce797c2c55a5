"""The parallel variants' two schedules against each other, in one run: worker processes (the
baseline) and one lockstep process, 16 workers, physical states and pixels.

    .venv/bin/python bench/bench_lockstep.py [--steps 20000] [--pixel-steps 4000] [--workers 16]

Run it on an otherwise idle machine. Steps/s over a whole run (start-up included) and in steady
state, each divided by the cores the schedule occupies (processes: all of them, at most one per
worker; lockstep: one).
"""

import argparse
import os

import torch

from reacher.experiments.benchmarks import schedule_throughput

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--pixel-steps", type=int, default=4_000)
    parser.add_argument("--workers", type=int, default=16)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"cores: {os.cpu_count()}, torch threads: {torch.get_num_threads()}, torch {torch.__version__}")
    table = schedule_throughput(args.steps, args.pixel_steps, args.workers)
    print(table.to_string(index=False, float_format="{:,.2f}".format))
