"""Training throughput: our three DDPG variants against Stable-Baselines3's DDPG, in one run.

    .venv/bin/python bench/bench_training.py [--steps 3000] [--workers 16] [--scaling 1 2 4]

Same network sizes (400/300), batch, replay and noise for ours and SB3's; one torch thread for
the baseline and SB3 (as for every worker). Then the asynchronous variant's scaling with the
number of workers.
"""

import argparse
import os

import pandas as pd
import torch

from reacher.experiments.benchmarks import parallel_training_rate, training_throughput

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="timed steps (per worker for the parallel variants)")
    parser.add_argument("--workers", type=int, default=16)
    parser.add_argument("--scaling", type=int, nargs="*", default=[1, 2, 4])
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"cores: {os.cpu_count()}, torch threads: {torch.get_num_threads()}")
    table = training_throughput(args.steps, args.workers)
    print(table.to_string(index=False, float_format="{:,.0f}".format))
    ours, sb3 = table["steps/s (steady)"].iloc[0], table["steps/s (steady)"].iloc[1]
    print(f"our DDPG / SB3 DDPG: {ours / sb3:.2f}x")
    rows = []
    for workers in args.scaling:
        _, steady = parallel_training_rate("async_ddpg", max(args.steps * workers, 20_000), workers)
        rows.append({"workers": workers, "steps/s (steady)": steady})
    scaling = pd.DataFrame(rows)
    scaling["vs 1 worker"] = scaling["steps/s (steady)"] / scaling["steps/s (steady)"].iloc[0]
    print("asynchronous DDPG scaling:")
    print(scaling.to_string(index=False, float_format="{:,.2f}".format))
