"""State models of thesis 6.2: pretraining cost per batch, and the DDPG's speed on encoded pixels.

    .venv/bin/python bench/bench_state_models.py [--batches 20] [--steps 3000] [--threads 1]

First each model's forward and backward pass on a batch of 250 (Adam step included), for the
chosen sizes (``StateModelConfig()``) and for a first sketch with 32 filters and 200 hidden
units, and the encoding of one frame; then the DDPG baseline's steps/s on physical states and on
pixels encoded by a (fresh) internal model, measured in one run (the named baseline: physical
states, the same core).
"""

import argparse
import os
import tempfile
import time
from pathlib import Path

import pandas as pd
import torch

from reacher.experiments.benchmarks import encoded_training_throughput
from reacher.profiles import StateModelConfig
from reacher.representations import MODEL_KINDS, build_state_model, save_state_model


def batch_cost(kind: str, config: StateModelConfig, batches: int) -> tuple[float, float]:
    """Seconds per training batch of 250 and per encoded frame."""
    model = build_state_model(kind, config)
    optimizer = torch.optim.Adam(model.parameters())
    batch = {"frames": torch.randint(0, 256, (config.batch_size, 64, 64), dtype=torch.uint8),
             "states": torch.rand(config.batch_size, 4), "next_states": torch.rand(config.batch_size, 4),
             "actions": torch.rand(config.batch_size, 2) * 2 - 1}

    def step() -> None:
        loss = sum(model.losses(batch).values())
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    step()
    start = time.perf_counter()
    for _ in range(batches):
        step()
    per_batch = (time.perf_counter() - start) / batches
    frame = batch["frames"][:1]
    with torch.no_grad():
        model.encode(frame)
        start = time.perf_counter()
        for _ in range(200):
            model.encode(frame)
    return per_batch, (time.perf_counter() - start) / 200


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=20)
    parser.add_argument("--steps", type=int, default=3000, help="timed DDPG steps on each observation")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"cores: {os.cpu_count()}, torch threads: {torch.get_num_threads()}")
    configs = {"chosen (2 × 16 filters, 128 hidden)": StateModelConfig(),
               "first sketch (2 × 32 filters, 200 hidden)": StateModelConfig(conv_filters=(32, 32), hidden=200)}
    rows = []
    for name, config in configs.items():
        for kind in MODEL_KINDS:
            per_batch, per_frame = batch_cost(kind, config, args.batches)
            rows.append({"sizes": name, "model": kind, "ms per batch of 250": 1000 * per_batch,
                         "batches/s": 1 / per_batch, "ms per frame (encode)": 1000 * per_frame})
    print(pd.DataFrame(rows).to_string(index=False, float_format="{:,.2f}".format))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "internal.model.pt"
        save_state_model(build_state_model("internal"), path)
        speed = encoded_training_throughput(path, args.steps, background_noise=True)
    print(speed.to_string(index=False, float_format="{:,.3f}".format))
