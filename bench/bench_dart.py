"""Dart reacher throughput: steps/s with and without pixels, and the renderer alone.

    .venv/bin/python bench/bench_dart.py [--seconds 3]
"""

import argparse
import os

from reacher.experiments.benchmarks import dart_throughput

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    print(f"cores: {os.cpu_count()}")
    table = dart_throughput(args.seconds)
    print(table.to_string(index=False, formatters={"rate": "{:,.0f}".format}))
    state, pixels = table["rate"].iloc[0], table["rate"].iloc[1]
    print(f"pixels cost {state / pixels:.1f}x the time of a state-only step")
