"""End-to-end learning from pixels (thesis 6.3): each learner's steps/s on pixels against the same
learner on the physical states, measured in one run on this machine.

    .venv/bin/python bench/bench_pixels.py [--steps 2000] [--workers 2]
"""

import argparse

import torch

from reacher.experiments.benchmarks import pixel_training_throughput

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(pixel_training_throughput(args.steps, args.workers).to_string(index=False))
