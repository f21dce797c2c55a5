"""How precisely a pixel encoder's features say where the gripper and the target are: the error of a
linear probe (least squares on 1 500 random frames, RMSE in arm units on 500 others; the success
radius is 0.1, the reach 0.9).

Two uses, one table each:

- the ceiling of an architecture: the encoder and a linear head trained *supervised* on the true
  positions for ``--steps`` Adam steps of 128 frames (what no reinforcement learner gets, an upper
  bound on what its critic can teach), for each conv stack and starting keypoint temperature
  below, with the keypoints' spread across frames before training;
- a trained run: ``--checkpoint`` files of ``VectorisedDDPG`` (``/tmp/…pt`` or a run's
  ``results/<profile>/<experiment>/checkpoints/…pt``): the probe on its critic-trained encoder,
  and by the gripper's distance to the target, how often its actor's action and its critic's
  ∂Q/∂a (at that action) point the way the reward rises (∂r/∂a at a = 0, through the kinematics).
  On the 4-update learner's seed 0 at 200 000 steps the actor agreed in 0.93 of the states 0.4 or
  more from the target and in 0.69 of those 0.10–0.15 away (the critic 0.79 and 0.61). Then the
  actor on 100 test episodes: how many it reaches, how close the others came, and how many stalled
  (their last 200 steps within 0.2 of the target); and how much of the gripper's dot the target
  star, drawn over the arm, covers at each distance (0.17 at 0.10, 0.08 at 0.12, 0.02 at 0.15).
  That learner (seed 0, 200 000 steps) reached 67 of 100; its 33 failures came to 0.156 (median)
  and 15 stalled. On finer maps (``FINE_KEYPOINT_MAPS``, seed 0 at 247 680 steps) the probe's
  gripper RMSE halves (0.086 against 0.168) and the actor agrees more in every band (0.80 at
  0.10–0.15, 0.93–0.96 further), yet it reached 59: its 41 failures came to 0.122 (median) and 34
  stalled, just outside the 0.1 radius, where the star hides little of the gripper.

Why they stall: most chatter. The finer-map learner's seed 1 at 199 424 steps reached 67; of its 23
stalled failures 20 chattered (actions of 0.4 and more whose mean over the last 200 steps is about
zero: a step there and a step back) and 3 stood. Its probe's gripper estimate travels 2.29 times
the gripper's path along the smooth elbow sweeps (``sweep_path_ratio``): the keypoints wobble by
fractions of a pixel as the arm moves, so next to the target the direction the actor reads can
flip from one step to the next. Strided convolutions alias sub-pixel motion; trained supervised
(2 000 steps, one core beside two runs) the finer maps' ratio is 1.95 (gripper RMSE 0.046, 262
CPU-s), and with the first layer at stride 1 and the second at stride 2 (33×33 maps too) 1.81
(gripper RMSE 0.031, 409 CPU-s). As the vectorised learner's encoder (seed 0, 4 updates a vector
step) that stack reached 53 % / 503.6 mean steps at 50 000 steps, against the finer maps' 34 % / 679
and the 17×17 maps' 31 % / 718 on the same test episodes, at about 2.8 times the finer maps' time a
step (2 091 s to 50 000 steps against 1 485 s to 100 000, each beside another run). With 8 channels
in that first layer (supervised: gripper RMSE 0.034, ratio 1.81, 278 CPU-s) it reached 30 % / 726.8
at 50 000 steps (1 082 s): no gain. Single-seed probes on 100 episodes (a standard error of ~5 points).

    .venv/bin/python bench/bench_encoder_localisation.py [--steps 2000] [--checkpoint PATH ...]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from reacher.envs.kinematics import (
    MAX_DISTANCE_CHANGE, REACH, STEP_ANGLE, forward_kinematics, gripper_distance, sample_starts,
)
from reacher.envs.planar import PlanarReacherEnv
from reacher.envs.planar_rendering import FastRenderer
from reacher.envs.task import reach_reward
from reacher.learning.algorithms.vectorised_ddpg import VectorisedDDPG
from reacher.learning.checkpoints import load_checkpoint
from reacher.learning.networks import KeypointFront, conv_front

DISTANCE_BANDS = ((0.10, 0.15), (0.15, 0.25), (0.25, 0.4), (0.4, 0.8), (0.8, 1.8))

ARCHITECTURES = {
    "16 4×4 /4, 16 3×3 /1": ((16, 4, 4), (16, 3, 1)),
    "16 4×4 /2, 16 3×3 /2 (VECTOR_PIXEL_LEARNER)": ((16, 4, 2), (16, 3, 2)),
    "16 4×4 /2, 16 3×3 /1 (FINE_KEYPOINT_MAPS)": ((16, 4, 2), (16, 3, 1)),
    "16 4×4 /1, 16 3×3 /2": ((16, 4, 1), (16, 3, 2)),
    "32 4×4 /2, 32 3×3 /2": ((32, 4, 2), (32, 3, 2)),
}
TEMPERATURES = (1.0, 0.05)


def frames_and_positions(count: int, seed: int) -> tuple[torch.Tensor, np.ndarray]:
    """``count`` random frames (N, 64, 64, 1) and their (gripper x, y, target x, y)."""
    angles, target = sample_starts([np.random.default_rng([seed, i]) for i in range(count)])
    _, gripper = forward_kinematics(angles)
    return torch.as_tensor(FastRenderer(64).render(angles, target)[..., None]), np.concatenate([gripper, target], 1)


def with_bias(features: np.ndarray) -> np.ndarray:
    return np.concatenate([features, np.ones((len(features), 1))], 1)


def probe_weights(features: np.ndarray, positions: np.ndarray, fit: int = 1500) -> np.ndarray:
    """The linear probe: least squares from ``features`` (and a bias) to positions, on the first ``fit`` rows."""
    return np.linalg.lstsq(with_bias(features)[:fit], positions[:fit], rcond=None)[0]


def probe_error(features: np.ndarray, positions: np.ndarray, fit: int = 1500) -> tuple[float, float]:
    """RMSE (gripper, target) of the linear probe on the rows after the first ``fit``."""
    errors = (with_bias(features)[fit:] @ probe_weights(features, positions, fit) - positions[fit:]).reshape(-1, 2, 2)
    gripper, target = np.sqrt((errors ** 2).sum(-1).mean(0))
    return float(gripper), float(target)


@torch.no_grad()
def encode(encoder: torch.nn.Module, frames: torch.Tensor) -> np.ndarray:
    return torch.cat([encoder(frames[i:i + 500]) for i in range(0, len(frames), 500)]).double().numpy()


def states_at_distance(count: int, low: float, high: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``count`` random arms (angles) and targets between ``low`` and ``high`` from the gripper, within reach."""
    angles, targets = [], []
    while len(angles) < count:
        arm = rng.uniform(-np.pi, np.pi, 2)
        _, gripper = forward_kinematics(arm)
        distance, direction = rng.uniform(low, high), rng.uniform(-np.pi, np.pi)
        target = gripper + distance * np.array([np.cos(direction), np.sin(direction)])
        if np.hypot(*target) <= 0.98 * REACH:
            angles.append(arm)
            targets.append(target)
    return np.array(angles), np.array(targets)


def reward_gradient(angles: np.ndarray, targets: np.ndarray, eps: float = 1e-3) -> np.ndarray:
    """∂r/∂a at a = 0 by central differences of the thesis' reward, (N, 2)."""
    def reward(action: np.ndarray) -> np.ndarray:
        return reach_reward(gripper_distance(angles, targets), gripper_distance(angles + action * STEP_ANGLE, targets),
                            MAX_DISTANCE_CHANGE)
    return np.stack([(reward(e) - reward(-e)) / (2 * eps) for e in (np.array([eps, 0.0]), np.array([0.0, eps]))], 1)


def direction_by_distance(actor: torch.nn.Module, critic: torch.nn.Module, states: int = 400) -> list[dict]:
    """Per distance band: the share of states where the actor's action, and the critic's ∂Q/∂a at
    it, have a positive dot product with ∂r/∂a, and the actor's mean |a|."""
    rng, renderer, rows = np.random.default_rng(5), FastRenderer(64), []
    for low, high in DISTANCE_BANDS:
        angles, targets = states_at_distance(states, low, high, rng)
        rises = reward_gradient(angles, targets)
        frames = torch.as_tensor(renderer.render(angles, targets)[..., None])
        with torch.no_grad():
            action = actor(frames).clamp(-1, 1)
        action.requires_grad_(True)
        critic(frames, action).sum().backward()
        rows.append({"distance": f"{low:.2f}–{high:.2f}",
                     "actor along ∂r/∂a": float(((action.detach().numpy() * rises).sum(1) > 0).mean()),
                     "critic along ∂r/∂a": float(((action.grad.numpy() * rises).sum(1) > 0).mean()),
                     "actor mean |a|": float(action.detach().abs().mean())})
    return rows


def where_tests_end(actor: torch.nn.Module, episodes: int = 100, seed: int = 1_000_000) -> dict:
    """The actor on the pixel reacher's test episodes (seeds ``seed + i``): how many it reaches, and
    for the others how close the gripper came, where it ended, and the share that spent their last
    200 steps within 0.2 of the target (stalled next to it, not lost). A stalled arm *chatters*
    when its actions there are large but cancel (mean |a| > 0.1, |mean a| < a tenth of it: it
    steps back and forth) and *stands* when they are small (mean |a| ≤ 0.1)."""
    env, closest, last, stalled, chattering, standing = PlanarReacherEnv(observation="pixels"), [], [], 0, 0, 0
    for i in range(episodes):
        frame, _ = env.reset(seed=seed + i)
        distances, actions, reached = [], [], False
        while not reached and len(distances) < env.max_episode_steps:
            with torch.no_grad():
                action = actor(torch.as_tensor(frame)).clamp(-1, 1).numpy()
            frame, _, reached, _, _ = env.step(action)
            distances.append(float(gripper_distance(env._angles, env._target)))
            actions.append(action)
        if not reached:
            closest.append(min(distances))
            last.append(distances[-1])
            if max(distances[-200:]) < 0.2:
                stalled += 1
                size, net = np.abs(actions[-200:]).mean(), np.linalg.norm(np.mean(actions[-200:], axis=0))
                chattering += int(size > 0.1 and net < 0.1 * size)
                standing += int(size <= 0.1)
    return {"reached": episodes - len(closest), "failed": len(closest),
            "closest (median, 10–90 %)": np.percentile(closest, [50, 10, 90]) if closest else [],
            "last (median)": float(np.median(last)) if last else np.nan, "stalled within 0.2": stalled,
            "of them chattering": chattering, "standing": standing}


def elbow_sweeps(arms: int = 20, seed: int = 3) -> list[tuple[torch.Tensor, np.ndarray]]:
    """For ``arms`` random arms and targets: frames of the elbow turning 12° in 0.1° steps (the
    gripper moves 0.094 in 120 steps of under a twentieth of a pixel), and the gripper's positions."""
    rng, renderer, turns = np.random.default_rng(seed), FastRenderer(64), np.radians(np.arange(0, 12, 0.1))
    sweeps = []
    for _ in range(arms):
        start, target = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-0.5, 0.5, (1, 2))
        angles = np.stack([np.full_like(turns, start[0]), start[1] + turns], 1)
        frames = renderer.render(angles, np.repeat(target, len(angles), 0))[..., None]
        sweeps.append((torch.as_tensor(frames), forward_kinematics(angles)[1]))
    return sweeps


def sweep_path_ratio(encoder: torch.nn.Module, weights: np.ndarray, sweeps: list) -> float:
    """How much the linear probe's (``weights``) gripper estimate wanders while the gripper moves
    smoothly: the median over ``sweeps`` of its path length over the gripper's (1: as smooth)."""
    ratios = []
    for frames, gripper in sweeps:
        estimate = with_bias(encode(encoder, frames)) @ weights[:, :2]
        ratios.append(np.linalg.norm(np.diff(estimate, axis=0), axis=1).sum()
                      / np.linalg.norm(np.diff(gripper, axis=0), axis=1).sum())
    return float(np.median(ratios))


def gripper_covered(distances: tuple[float, ...] = (0.05, 0.10, 0.12, 0.15, 0.20), arms: int = 400) -> dict:
    """The share of the gripper dot's white pixels that the target star (drawn over the arm) covers,
    with the target ``distance`` from the gripper in a random direction."""
    rng, renderer = np.random.default_rng(0), FastRenderer(64)
    angles = rng.uniform(-np.pi, np.pi, (arms, 2))
    _, gripper = forward_kinematics(angles)
    alone = renderer.render(angles, np.full((arms, 2), 5.0)).astype(float)  # the target off the frame
    rows, cols = np.mgrid[0:64, 0:64] + 0.5
    dot = np.hypot(cols - (gripper[:, :1, None] + 1) * 32, rows - (1 - gripper[:, 1:, None]) * 32) < 2.5
    dot &= alone > 200
    shares = {}
    for distance in distances:
        direction = rng.uniform(-np.pi, np.pi, arms)
        target = gripper + distance * np.stack([np.cos(direction), np.sin(direction)], 1)
        covered = (renderer.render(angles, target).astype(float) < 200) & dot
        shares[distance] = float(covered.sum() / dot.sum())
    return shares


def supervised_ceiling(layers: tuple, temperature: float, steps: int, test: tuple, sweeps: list) -> dict:
    torch.manual_seed(0)
    encoder = KeypointFront((64, 64, 1), layers, centred=True, temperature=temperature)
    spread = float(encode(encoder, test[0]).std(0).mean())
    head = torch.nn.Linear(encoder.features, 4)
    optimiser = torch.optim.Adam([*encoder.parameters(), *head.parameters()], lr=1e-3)
    started = time.process_time()
    for step in range(steps):
        frames, positions = frames_and_positions(128, 1000 + step)
        loss = ((head(encoder(frames)) - torch.as_tensor(positions, dtype=torch.float32)) ** 2).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    cpu = time.process_time() - started
    features = encode(encoder, test[0])
    gripper, target = probe_error(features, test[1])
    return {"spread at the start": spread, "gripper RMSE": gripper, "target RMSE": target,
            "sweep path ratio": sweep_path_ratio(encoder, probe_weights(features, test[1]), sweeps),
            "temperature at the end": float(encoder.log_temperature.detach().exp()), "CPU s": cpu}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--checkpoint", nargs="*", default=[], type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)
    test, sweeps = frames_and_positions(2000, 99), elbow_sweeps()
    for path in args.checkpoint:
        saved = load_checkpoint(path)
        hp = saved["hyperparameters"]
        encoder = conv_front((64, 64, 1), hp)
        encoder.load_state_dict(saved["encoder"])
        features = encode(encoder.eval(), test[0])
        gripper, target = probe_error(features, test[1])
        ratio = sweep_path_ratio(encoder, probe_weights(features, test[1]), sweeps)
        print(f"{path} at {saved['step']:,} steps: gripper RMSE {gripper:.3f}, target RMSE {target:.3f}, "
              f"sweep path ratio {ratio:.2f}", flush=True)
        agent = VectorisedDDPG("reacher/PixelPlanarReacher-v0", hp, seed=0)
        agent.load_state_dict(saved)
        actor = agent.actor_cpu()
        for row in direction_by_distance(actor, agent.critic_cpu()):
            print("  " + ", ".join(f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()),
                  flush=True)
        ends = where_tests_end(actor)
        print("  test episodes: " + ", ".join(f"{k} {np.round(v, 3).tolist() if isinstance(v, np.ndarray) else v}"
                                             for k, v in ends.items()), flush=True)
    if args.checkpoint:
        print("the star covers this share of the gripper's dot, by distance: "
              + ", ".join(f"{d:.2f}: {share:.2f}" for d, share in gripper_covered().items()))
        return
    print(f"supervised ceiling after {args.steps} steps of 128 frames (one thread)")
    for name, layers in ARCHITECTURES.items():
        for temperature in TEMPERATURES:
            row = supervised_ceiling(layers, temperature, args.steps, test, sweeps)
            print(f"{name}, temperature {temperature:g}: " + ", ".join(f"{k} {v:.3f}" for k, v in row.items()),
                  flush=True)


if __name__ == "__main__":
    main()
