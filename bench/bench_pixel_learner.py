"""The pixel learner beyond the thesis (``SharedEncoderDDPG``): the cost of one update at its batch
for each conv encoder tried, against the thesis' front (16 filters of 5×5, stride 2, twice), in one
run on this machine, one thread. The cheapest encoder is the one ``PIXEL_LEARNER`` uses.
Then the memory layout the conv fronts feed their convolutions: a forward and backward pass of
``VECTOR_PIXEL_LEARNER``'s encoder at its batch, channels first against channels last (the frames'
own layout, which ``ConvFront`` uses).

    .venv/bin/python bench/bench_pixel_learner.py [--updates 30]
"""

import argparse
import time

import numpy as np
import torch
from torch import nn

from reacher.learning.algorithms.shared_encoder_ddpg import SharedEncoderDDPG
from reacher.learning.networks import conv_stack
from reacher.profiles import PIXEL_LEARNER, VECTOR_PIXEL_LEARNER, get_hyperparameters

ENCODERS = {
    "thesis: 16 5×5 /2, 16 5×5 /2": ((16, 5, 2), (16, 5, 2)),
    "DrQ-v2-like: 16 3×3 /2, 16 3×3 /2, 32 3×3 /2": ((16, 3, 2), (16, 3, 2), (32, 3, 2)),
    "chosen: 16 4×4 /4, 32 3×3 /2": ((16, 4, 4), (32, 3, 2)),
}


def update_milliseconds(conv_layers: tuple, updates: int) -> float:
    """Median wall time of one update (encoder, twin critics, actor, targets) on a filled memory."""
    hp = get_hyperparameters(**{**PIXEL_LEARNER, "conv_layers": conv_layers, "replay_size": 2000})
    agent = SharedEncoderDDPG("reacher/PixelPlanarReacher-v0", hp, seed=0)
    frame, _ = agent.env.reset()
    for _ in range(2000):
        action = agent.rng.uniform(-1, 1, 2)
        next_frame, reward, terminated, truncated, _ = agent.env.step(action)
        agent.memory.add(frame, action, reward, next_frame, terminated)
        frame = agent.env.reset()[0] if terminated or truncated else next_frame
    times = []
    for _ in range(updates + 3):
        started = time.perf_counter()
        agent.update(*agent.memory.sample(hp.batch_size))
        times.append(time.perf_counter() - started)
    return 1000 * float(np.median(times[3:]))


def layout_milliseconds(memory_format: torch.memory_format, passes: int) -> float:
    """Median wall time of a forward and backward pass of the keypoint learner's convolutions."""
    net: nn.Module = conv_stack(1, 64, VECTOR_PIXEL_LEARNER["conv_layers"])[0]
    frames = torch.randint(0, 256, (VECTOR_PIXEL_LEARNER["batch_size"], 64, 64, 1), dtype=torch.uint8)
    times = []
    for _ in range(passes + 3):
        started = time.perf_counter()
        x = frames.permute(0, 3, 1, 2).to(torch.float32) / 255.0
        net(x.clone(memory_format=memory_format)).sum().backward()
        times.append(time.perf_counter() - started)
    return 1000 * float(np.median(times[3:]))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=30)
    args = parser.parse_args()
    torch.set_num_threads(1)
    baseline = None
    for name, layers in ENCODERS.items():
        ms = update_milliseconds(layers, args.updates)
        baseline = baseline or ms
        print(f"{name:48s} {ms:7.1f} ms an update at batch {PIXEL_LEARNER['batch_size']}  "
              f"({ms / baseline:.2f} of the thesis')")
    first = layout_milliseconds(torch.contiguous_format, args.updates)
    last = layout_milliseconds(torch.channels_last, args.updates)
    print(f"keypoint encoder, forward and backward at batch {VECTOR_PIXEL_LEARNER['batch_size']}: channels first "
          f"{first:.1f} ms, channels last {last:.1f} ms ({first / last:.2f}×)")
