"""Planar reacher throughput: single vs batched environment, state vs pixels, matplotlib vs fast renderer.

    .venv/bin/python bench/bench_planar.py [--seconds 3] [--batch 4096]

All rates come from one run on this machine, so the ratios compare like with like.
"""

import argparse
import os

import torch

from reacher.experiments.benchmarks import planar_speedups, planar_throughput

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--batch", type=int, default=4096)
    args = parser.parse_args()
    print(f"cores: {os.cpu_count()}, torch threads: {torch.get_num_threads()}")
    table = planar_throughput(args.seconds, args.batch)
    print(table.to_string(index=False, formatters={"rate": "{:,.0f}".format}))
    print(planar_speedups(table).to_string(index=False, formatters={"value": "{:.1f}x".format}))
