"""Throughput measurements shared by ``bench/`` and the notebooks: rates measured in one run (the
experiments' layer: measuring steps and trains, which reporting never does; the figure is in
:mod:`reacher.reporting.plots`).
Training rates are measured on one torch thread (each worker process on its own), as the
experiment runner trains."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from reacher.device import one_torch_thread
from reacher.envs.dart import DartReacherEnv
from reacher.envs.dart_rendering import DartRenderer
from reacher.envs.kinematics import sample_starts
from reacher.envs.planar import PlanarReacherEnv, PlanarReacherVecEnv
from reacher.envs.planar_rendering import FastRenderer, MatplotlibRenderer
from reacher.registry import make_env
from reacher.simulation.async_environment import AsyncEnvironment, step_all
from reacher.simulation.remote import RemoteEnv

def measure_rate(call: Callable[[], object], work_per_call: int, seconds: float) -> float:
    """Units of work per second of ``call`` (after one warm-up call), timed for about ``seconds``."""
    call()
    calls, start = 0, time.perf_counter()
    while True:
        call()
        calls += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return calls * work_per_call / elapsed


def _single_env_rate(seconds: float, env_class: type = PlanarReacherEnv, **kwargs) -> float:
    env = env_class(**kwargs)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(1000, 2)).astype(np.float32)
    counter = iter(range(10**12))

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(actions[next(counter) % 1000])
        if terminated or truncated:
            env.reset()

    return measure_rate(step, 1, seconds)


def _vec_env_rate(seconds: float, batch: int, **kwargs) -> float:
    env = PlanarReacherVecEnv(batch, **kwargs)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(batch, 2)).astype(np.float32)
    if env.device is not None:
        actions = torch.as_tensor(actions, device=env.device)
        if env.device.type == "cuda":  # time finished work, not queued kernels
            return measure_rate(lambda: (env.step(actions), torch.cuda.synchronize()), batch, seconds)
    return measure_rate(lambda: env.step(actions), batch, seconds)


def _renderer_rate(renderer, seconds: float, batch: int) -> float:
    angles, target = sample_starts([np.random.default_rng([1, i]) for i in range(batch)])
    return measure_rate(lambda: renderer.render(angles, target), batch, seconds)


def planar_throughput(seconds: float = 2.0, batch: int = 4096, device: torch.device | None = None) -> pd.DataFrame:
    """Steps/s of the planar reacher, single and batched, and frames/s of both renderers.

    Columns: ``what``, ``observation``, ``arms`` (environments stepped per call), ``rate``, ``unit``.
    The matplotlib renderer draws one frame per call (that is how it works); the fast one a batch.
    With ``device``, the batched environment is measured on torch tensors there too.
    """
    rows = [
        ("PlanarReacherEnv", "state", 1, _single_env_rate(seconds, observation="state"), "steps/s"),
        ("PlanarReacherEnv", "pixels (fast renderer)", 1, _single_env_rate(seconds, observation="pixels"), "steps/s"),
        ("PlanarReacherEnv", "pixels (matplotlib renderer)", 1,
         _single_env_rate(seconds, observation="pixels", renderer="matplotlib"), "steps/s"),
        ("PlanarReacherVecEnv", "state", batch, _vec_env_rate(seconds, batch, observation="state"), "arm-steps/s"),
        ("PlanarReacherVecEnv", "pixels", batch, _vec_env_rate(seconds, batch, observation="pixels"), "arm-steps/s"),
    ]
    if device is not None:
        for observation in ("state", "pixels"):
            rows.append((f"PlanarReacherVecEnv (torch, {device})", observation, batch,
                         _vec_env_rate(seconds, batch, observation=observation, device=device), "arm-steps/s"))
    render_batch = min(batch, 1024)  # past ~1000 frames a batch the fast renderer is no faster
    for noise in (False, True):
        label = "with noise" if noise else "no noise"
        rows.append(("MatplotlibRenderer", label, 1, _renderer_rate(MatplotlibRenderer(64, noise), seconds, 1),
                     "frames/s"))
        rows.append(("FastRenderer", label, render_batch,
                     _renderer_rate(FastRenderer(64, noise), seconds, render_batch), "frames/s"))
    return pd.DataFrame(rows, columns=["what", "observation", "arms", "rate", "unit"])


def dart_throughput(seconds: float = 2.0) -> pd.DataFrame:
    """Steps/s of the Dart reacher with and without pixels, and frames/s of its renderer alone.

    Same columns as :func:`planar_throughput`.
    """
    env = DartReacherEnv()
    env.reset(seed=0)
    rows = [
        ("DartReacherEnv", "state", 1, _single_env_rate(seconds, DartReacherEnv, observation="state"), "steps/s"),
        ("DartReacherEnv", "pixels", 1, _single_env_rate(seconds, DartReacherEnv, observation="pixels"), "steps/s"),
        ("DartRenderer", "64×64", 1, measure_rate(DartRenderer(env.model.world, 64).render, 1, seconds), "frames/s"),
        ("DartRenderer", "256×256", 1, measure_rate(DartRenderer(env.model.world, 256).render, 1, seconds), "frames/s"),
    ]
    return pd.DataFrame(rows, columns=["what", "observation", "arms", "rate", "unit"])


def _rollout_rate(envs: list, seconds: float) -> float:
    """Environment steps per second of ``envs`` stepped together with random actions."""
    rng = np.random.default_rng(0)
    for i, env in enumerate(envs):
        env.reset(seed=i)

    def step() -> None:
        actions = rng.uniform(-1, 1, size=(len(envs), 2)).astype(np.float32)
        for env, (_, _, terminated, truncated, _) in zip(envs, step_all(envs, list(actions))):
            if terminated or truncated:
                env.reset()

    return measure_rate(step, len(envs), seconds)


def parallel_throughput(env_id: str, env_kwargs: dict, counts: list[int], seconds: float,
                        server_address: tuple[str, int]) -> pd.DataFrame:
    """Steps/s of one local environment, and of N AsyncEnvironments and N server clients.

    Columns: ``mode`` (local, AsyncEnvironment, server), ``N``, ``steps/s`` (all N together).
    """
    local = make_env(env_id, **env_kwargs)
    rows = [("local", 1, _rollout_rate([local], seconds))]
    modes = (("AsyncEnvironment", lambda: AsyncEnvironment(env_id, **env_kwargs)),
             ("server", lambda: RemoteEnv(*server_address, env_id, **env_kwargs)))
    for count, (mode, make) in tqdm([(count, mode) for count in counts for mode in modes],
                                    desc=f"throughput, {env_id}", unit="setting", leave=False):
        envs = [make() for _ in range(count)]
        try:
            rows.append((mode, count, _rollout_rate(envs, seconds)))
        finally:
            for env in envs:
                env.close()
    return pd.DataFrame(rows, columns=["mode", "N", "steps/s"])


def parallel_training_rate(algorithm: str, steps: int, workers: int, env_id: str = "reacher/PlanarReacher-v0",
                           schedule: str = "processes") -> tuple[float, float]:
    """(steps/s over the whole call, start-up included; steps/s in steady state, from the run's
    own episode records) of the distributed or asynchronous variant with ``workers`` workers."""
    from reacher.learning.training import train

    start = time.perf_counter()
    record = train(algorithm, env_id, steps=steps, seed=0, workers=workers, progress=False, device="cpu",
                   schedule=schedule).record.sort_values("wall_time")
    overall = steps / (time.perf_counter() - start)
    if len(record) < 2 * workers:  # too few episodes to time a steady state
        return overall, float("nan")
    span = max(record["wall_time"].iloc[-1] - record["wall_time"].iloc[0], 1e-9)
    return overall, (record["step"].iloc[-1] - record["step"].iloc[0]) / span


@one_torch_thread()
def training_throughput(steps: int, workers: int = 16, env_id: str = "reacher/PlanarReacher-v0") -> pd.DataFrame:
    """Environment steps/s and updates/s of the three variants and of SB3's DDPG, in one run.

    The baseline and SB3 are timed after their warm-up, when every step carries an update. The
    distributed and asynchronous variants run ``steps × workers`` steps and are timed over the
    whole call and in steady state (NaN when too few episodes end to tell), in worker processes
    (:func:`schedule_throughput` sets the two schedules side by side); their workers update once
    per ``update_every`` steps (or at a terminal state), so their updates/s are at least steps/s ÷
    ``update_every``.
    """
    from reacher.learning.algorithms.ddpg import DDPG
    from reacher.profiles import Hyperparameters
    from reacher.learning.sb3_baseline import sb3_ddpg

    hp = Hyperparameters()
    agent = DDPG(env_id, hp, seed=0)
    agent.learn(hp.warmup_steps, progress=False)
    start = time.perf_counter()
    agent.learn(hp.warmup_steps + steps, progress=False)
    ours = steps / (time.perf_counter() - start)
    model = sb3_ddpg(env_id, hp, seed=0)
    model.learn(hp.warmup_steps)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    sb3 = steps / (time.perf_counter() - start)
    rows = [("DDPG (ours)", 1, "", ours, ours, ours), ("DDPG (Stable-Baselines3)", 1, "", sb3, sb3, sb3)]
    for name, algorithm in tqdm((("distributed DDPG", "distributed_ddpg"), ("asynchronous DDPG", "async_ddpg")),
                                desc="training throughput, parallel variants", unit="variant", leave=False):
        overall, steady = parallel_training_rate(algorithm, steps * workers, workers, env_id)
        rows.append((name, workers, "processes", overall, steady, steady / hp.update_every))
    return pd.DataFrame(rows, columns=["algorithm", "workers", "schedule", "steps/s (whole run)", "steps/s (steady)",
                                       "updates/s"])


@one_torch_thread()
def schedule_throughput(steps: int, pixel_steps: int, workers: int = 16) -> pd.DataFrame:
    """Both schedules of both parallel variants with ``workers`` workers, in one call: steps/s over
    a whole run of ``steps`` (``pixel_steps`` on pixels) steps from the start, process start-up
    included, and in steady state (NaN when too few episodes end to tell), each also per core
    occupied: worker processes keep every core of this machine busy (at most one per worker), the
    lockstep schedule one. ``speedup per core`` is lockstep's rate per core over the processes'."""
    from reacher.learning.algorithms import PARALLEL_ALGORITHMS

    cores = {"processes": min(workers, os.cpu_count() or 1), "lockstep": 1}
    rows = []
    settings = [(observation, env_id, n, algorithm, schedule)
                for observation, env_id, n in (("physical states", "reacher/PlanarReacher-v0", steps),
                                               ("pixels", "reacher/PixelPlanarReacher-v0", pixel_steps))
                for algorithm in PARALLEL_ALGORITHMS for schedule in ("processes", "lockstep")]
    for observation, env_id, n, algorithm, schedule in tqdm(settings, desc="schedules", unit="run", leave=False):
        overall, steady = parallel_training_rate(algorithm, n, workers, env_id, schedule)
        rows.append({"algorithm": algorithm, "observation": observation, "schedule": schedule,
                     "workers": workers, "steps": n, "cores": cores[schedule], "steps/s (whole run)": overall,
                     "steps/s (steady)": steady, "per core (whole run)": overall / cores[schedule],
                     "per core (steady)": steady / cores[schedule]})
    table = pd.DataFrame(rows)
    for column in ("whole run", "steady"):
        per_core = table.pivot_table(index=["algorithm", "observation"], columns="schedule",
                                     values=f"per core ({column})", dropna=False)
        ratio = (per_core["lockstep"] / per_core["processes"]).rename(f"speedup per core ({column})")
        table = table.merge(ratio.reset_index(), on=["algorithm", "observation"])
    return table


def planar_speedups(table: pd.DataFrame) -> pd.DataFrame:
    """The ratios of a :func:`planar_throughput` table that the issue's targets are about."""
    rate = lambda what, observation: float(table.query("what == @what and observation == @observation")["rate"].iloc[0])  # noqa: E731
    rows = [
        ("fast / matplotlib renderer, no noise",
         rate("FastRenderer", "no noise") / rate("MatplotlibRenderer", "no noise")),
        ("fast / matplotlib renderer, with noise",
         rate("FastRenderer", "with noise") / rate("MatplotlibRenderer", "with noise")),
        ("batched / single environment, state",
         rate("PlanarReacherVecEnv", "state") / rate("PlanarReacherEnv", "state")),
        ("batched / single environment, pixels",
         rate("PlanarReacherVecEnv", "pixels") / rate("PlanarReacherEnv", "pixels (fast renderer)")),
    ]
    return pd.DataFrame(rows, columns=["ratio", "value"])


@one_torch_thread()
def wall_time_by_workers(steps: int, worker_counts: list[int],
                         env_id: str = "reacher/PlanarReacher-v0") -> pd.DataFrame:
    """Wall time of one training of ``steps`` environment steps: the baseline's, and the
    asynchronous variant's with each of ``worker_counts`` workers (start-up included, seed 0).

    Columns: ``algorithm``, ``workers``, ``steps``, ``wall time (s)``, ``steps/s``,
    ``speed-up over the baseline``. The baseline runs on one thread, as in the experiment runner,
    each worker of the asynchronous variant on one thread too.
    """
    from reacher.learning.training import train

    rows = []
    for algorithm, workers in tqdm([("ddpg", 1)] + [("async_ddpg", n) for n in worker_counts],
                                   desc="wall time by workers", unit="run", leave=False):
        start = time.perf_counter()
        train(algorithm, env_id, steps=steps, seed=0, device="cpu", progress=False,
              **({"workers": workers} if algorithm != "ddpg" else {}))
        seconds = time.perf_counter() - start
        rows.append(("DDPG baseline" if algorithm == "ddpg" else "asynchronous DDPG", workers, steps, seconds,
                     steps / seconds))
    table = pd.DataFrame(rows, columns=["algorithm", "workers", "steps", "wall time (s)", "steps/s"])
    table["speed-up over the baseline"] = table["wall time (s)"].iloc[0] / table["wall time (s)"]
    return table


@one_torch_thread()
def encoded_training_throughput(model_path: str | Path, steps: int, background_noise: bool = False,
                                device: str = "cpu") -> pd.DataFrame:
    """The DDPG baseline's steps/s on the physical states and on pixels encoded by the state model
    at ``model_path`` (``reacher/EncodedPlanarReacher-v0``), in one call, each timed after its
    warm-up when every step carries an update; and the ratio of the two."""
    from reacher.learning.algorithms.ddpg import DDPG
    from reacher.profiles import Hyperparameters

    hp = Hyperparameters()
    rates = {}
    for name, env_id, kwargs in tqdm((("physical states", "reacher/PlanarReacher-v0", {}),
                                      ("encoded pixels", "reacher/EncodedPlanarReacher-v0",
                                       {"model": str(model_path), "background_noise": background_noise})),
                                     desc="encoded training throughput", unit="run", leave=False):
        agent = DDPG(env_id, hp, seed=0, device=device, env_kwargs=kwargs)
        agent.learn(hp.warmup_steps, progress=False)
        start = time.perf_counter()
        agent.learn(hp.warmup_steps + steps, progress=False)
        rates[name] = steps / (time.perf_counter() - start)
    return pd.DataFrame([{"observation": name, "steps/s": rate, "share of physical": rate / rates["physical states"]}
                         for name, rate in rates.items()])


@one_torch_thread()
def pixel_training_throughput(steps: int, workers: int = 2, device: str = "cpu") -> pd.DataFrame:
    """Each learner's environment steps per second end to end on pixels
    (``reacher/PixelPlanarReacher-v0``) against the same learner on the physical states, in one
    call: the baseline and its DrQ form timed after the warm-up (every step carries an update),
    the parallel variants with ``workers`` workers over ``steps`` steps from the start (they
    update from the first)."""
    from reacher.learning.algorithms import ALGORITHMS
    from reacher.profiles import get_hyperparameters

    rows = []
    for algorithm, learner in tqdm(ALGORITHMS.items(), desc="pixel training throughput", unit="learner", leave=False):
        rates = {}
        for observation, env_id in (("physical states", "reacher/PlanarReacher-v0"),
                                    ("pixels", "reacher/PixelPlanarReacher-v0")):
            if learner.frames_only and observation == "physical states":
                continue
            parallel = learner.parallel
            hp = get_hyperparameters(workers=workers) if parallel else get_hyperparameters(**learner.default_overrides)
            agent = learner(env_id, hp, seed=0, device="cpu" if parallel else device)
            warmup = 0 if parallel else hp.warmup_steps
            if warmup:
                agent.learn(warmup, progress=False)
            start = time.perf_counter()
            agent.learn(warmup + steps, progress=False)
            rates[observation] = steps / (time.perf_counter() - start)
        baseline = rates.get("physical states", float("nan"))
        rows += [{"learner": algorithm, "observation": observation, "workers": workers if learner.parallel else 1,
                  "steps/s": rate, "share of physical states": rate / baseline}
                 for observation, rate in rates.items()]
    return pd.DataFrame(rows)
