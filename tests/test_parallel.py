"""AsyncEnvironment: real spawned processes behind the Gymnasium interface."""

import gc
import os
import signal
import time

import gymnasium as gym
import numpy as np
import psutil
import pytest

from reacher.simulation.async_environment import AsyncEnvironment, WorkerDiedError, child_memory, step_all

pytestmark = pytest.mark.usefixtures("no_orphans")


def local_trajectory(env_id, seed, actions, **kwargs):
    env = gym.make(env_id, **kwargs)
    observations = [env.reset(seed=seed)[0]]
    for action in actions:
        observation, reward, terminated, truncated, _ = env.step(action)
        observations.append(observation)
        if terminated or truncated:
            observations.append(env.reset()[0])
    return observations


@pytest.mark.parametrize("env_id, kwargs", [("reacher/PlanarReacher-v0", {"observation": "both"}),
                                            ("reacher/DartReacher-v0", {})])
def test_trajectory_equals_the_local_one(env_id, kwargs):
    actions = np.random.default_rng(0).uniform(-1, 1, size=(150, 2)).astype(np.float32)
    expected = local_trajectory(env_id, 9, actions, **kwargs)
    with AsyncEnvironment(env_id, **kwargs) as env:
        assert env.observation_space == gym.make(env_id, **kwargs).observation_space
        observations = [env.reset(seed=9)[0]]
        for action in actions:
            observation, _, terminated, truncated, _ = env.step(action)
            observations.append(observation)
            if terminated or truncated:
                observations.append(env.reset()[0])
    for got, want in zip(observations, expected, strict=True):
        if isinstance(want, dict):
            for key in want:
                np.testing.assert_array_equal(got[key], want[key])
        else:
            np.testing.assert_array_equal(got, want)


def test_errors_in_the_worker_are_raised_here_and_the_worker_goes_on():
    with AsyncEnvironment("reacher/PlanarReacher-v0") as env:
        env.reset(seed=0)
        with pytest.raises(ValueError, match=r"shape \(3,\)"):
            env.step(np.zeros(3))
        _, reward, *_ = env.step(np.zeros(2))
        assert reward == 0.0


def test_unknown_environment_is_a_clear_error():
    with pytest.raises(gym.error.Error, match="Nope"):
        AsyncEnvironment("reacher/Nope-v0")


def test_killed_worker_raises_within_seconds():
    env = AsyncEnvironment("reacher/PlanarReacher-v0")
    env.reset(seed=0)
    os.kill(env.pid, signal.SIGKILL)
    start = time.monotonic()
    with pytest.raises(WorkerDiedError, match="died"):
        env.step(np.zeros(2))
    assert time.monotonic() - start < 5
    with pytest.raises(RuntimeError, match="closed"):
        env.step(np.zeros(2))


def test_worker_that_dies_while_stepping_is_detected():
    env = AsyncEnvironment("reacher/PlanarReacher-v0")
    env.reset(seed=0)
    env.step_async(np.zeros(2))
    env.step_wait()
    pid = env.pid
    env.step_async(np.zeros(2))
    os.kill(pid, signal.SIGKILL)
    with pytest.raises(WorkerDiedError):
        env.step_wait()  # the reply may have been sent already; then the next call finds it dead
        env.step(np.zeros(2))


def test_close_and_garbage_collection_end_the_worker():
    env = AsyncEnvironment("reacher/PlanarReacher-v0")
    pid = env.pid
    env.close()
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    env = AsyncEnvironment("reacher/PlanarReacher-v0")
    pid = env.pid
    del env
    gc.collect()
    deadline = time.monotonic() + 5
    while (psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
           and time.monotonic() < deadline):
        time.sleep(0.05)
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE


def test_step_all_steps_many_in_parallel():
    envs = [AsyncEnvironment("reacher/PlanarReacher-v0") for _ in range(4)]
    try:
        for i, env in enumerate(envs):
            env.reset(seed=i)
        results = step_all(envs, [np.full(2, 0.5)] * 4)
        local = [local_trajectory("reacher/PlanarReacher-v0", i, [np.full(2, 0.5)])[1] for i in range(4)]
        for (observation, *_), expected in zip(results, local):
            np.testing.assert_array_equal(observation, expected)
        with pytest.raises(ValueError, match="3 actions for 4"):
            step_all(envs, [np.zeros(2)] * 3)
    finally:
        for env in envs:
            env.close()


def test_fork_shares_the_parents_memory_spawn_starts_fresh():
    size = 256 * 2**20
    fork, spawn = child_memory("fork", size), child_memory("spawn", size)
    assert fork["child RSS (MiB)"] > 200  # the parent's tensor is mapped into the forked child
    assert spawn["child RSS (MiB)"] < 200  # a fresh interpreter
    written = child_memory("fork", size, parent_writes=True)
    assert written["child USS (MiB)"] > 200  # once the parent writes, the child keeps its own copy
    with pytest.raises(ValueError, match="start_method='thread'"):
        child_memory("thread", size)
