"""Training entry point: checkpoints, resumption after a kill, dead workers, bad input."""

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import psutil
import pytest
import torch

from reacher.learning.algorithms.async_ddpg import AsyncDDPG
from reacher.learning.algorithms.workers import WorkerSetup, run_workers
from reacher.learning.checkpoints import load_checkpoint
from reacher.learning.training import train
from reacher.profiles import Hyperparameters

# one torch thread, as the runner: two test processes each on two threads oversubscribe CI's two
# cores, and a killed run's subprocess then missed its 180 s deadline beside other work
pytestmark = pytest.mark.usefixtures("no_orphans", "one_thread")
SHORT = {"max_episode_steps": 100, "warmup_steps": 200}  # many short episodes: many checkpoint chances


def run_in_subprocess_until(checkpoint, args: str, min_step: int) -> None:
    """Start a training in another process and kill it (SIGKILL) once its checkpoint has ``min_step``.
    The process runs torch on as many threads as this one: a seeded run is reproducible only for a
    given number of threads."""
    code = (f"import torch; torch.set_num_threads({torch.get_num_threads()}); "
            f"from reacher.learning.training import train; train({args}, checkpoint={str(checkpoint)!r}, "
            f"checkpoint_every=0.0, progress=False, device='cpu')")
    process = subprocess.Popen([sys.executable, "-c", code])
    try:
        wait_s, step = 600, None  # generous: only a hang should fail here
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            state = load_checkpoint(checkpoint) if checkpoint.exists() else None
            step = None if state is None else state["step"]
            if step is not None and step >= min_step:
                break
            assert process.poll() is None, "the training ended before it could be interrupted"
            time.sleep(0.2)
        else:
            pytest.fail(f"no checkpoint at step {min_step} or later within {wait_s} s (the last one: step {step})")
    finally:
        for child in psutil.Process(process.pid).children(recursive=True):
            child.kill()
        process.send_signal(signal.SIGKILL)
        process.wait()


def test_killed_baseline_resumes_exactly_where_it_stopped(tmp_path):
    checkpoint = tmp_path / "ddpg.pt"
    reference = train("ddpg", steps=2500, seed=3, progress=False, device="cpu", **SHORT)
    run_in_subprocess_until(checkpoint, "'ddpg', steps=2500, seed=3, max_episode_steps=100, warmup_steps=200", 1200)
    interrupted_at = load_checkpoint(checkpoint)["step"]
    assert 1200 <= interrupted_at < 2500
    resumed = train("ddpg", steps=2500, seed=3, checkpoint=checkpoint, progress=False, device="cpu", **SHORT)
    columns = ["episode", "success", "return", "length", "step"]
    assert resumed.record[columns].equals(reference.record[columns])
    for a, b in zip(resumed.actor.parameters(), reference.actor.parameters()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    start = time.monotonic()  # a finished run is not run again
    again = train("ddpg", steps=2500, seed=3, checkpoint=checkpoint, progress=False, device="cpu", **SHORT)
    assert time.monotonic() - start < 10 and again.record[columns].equals(reference.record[columns])


def test_killed_asynchronous_run_resumes_and_keeps_what_it_had(tmp_path):
    checkpoint = tmp_path / "async.pt"
    args = "'async_ddpg', steps=6000, seed=1, workers=2, max_episode_steps=100"
    run_in_subprocess_until(checkpoint, args, 2000)
    before = load_checkpoint(checkpoint)
    result = train("async_ddpg", steps=6000, seed=1, workers=2, max_episode_steps=100, checkpoint=checkpoint,
                   progress=False, device="cpu", checkpoint_every=0.5)
    assert result.record["step"].max() >= 5500  # the last episodes, cut by the step limit, are not recorded
    kept = result.record.iloc[: len(before["records"])]
    assert kept["step"].tolist() == [row[4] for row in before["records"]]
    assert set(result.record["worker"]) == {0, 1}


@pytest.mark.timeout(300)  # a kill that never comes must fail the test, not hang the suite
def test_a_dead_worker_is_a_clear_error_and_the_run_resumes_from_its_checkpoint(tmp_path):
    """A worker killed mid-run: the training raises, naming the death, within seconds; its
    checkpoint holds at least the step seen just before the kill; a second call resumes from it,
    keeping every episode recorded before the kill, and finishes."""
    checkpoint = tmp_path / "dead.pt"
    seen = {}

    def kill_a_worker():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            workers = [worker for server in psutil.Process().children()  # forked by the fork server
                       if "multiprocessing.forkserver" in " ".join(server.cmdline()) for worker in server.children()]
            state = load_checkpoint(checkpoint) if checkpoint.exists() else None
            if len(workers) >= 2 and state is not None and state["step"] > 500:
                seen.update(step=state["step"], records=len(state["records"]))
                workers[0].kill()
                seen["killed_at"] = time.monotonic()
                return
            time.sleep(0.2)

    killer = threading.Thread(target=kill_a_worker)
    killer.start()
    with pytest.raises(RuntimeError, match="died with exit code"):
        # far more steps than the kill needs; bounded, so that the run ends even if no kill came
        train("async_ddpg", steps=200_000, seed=0, workers=2, checkpoint=checkpoint, checkpoint_every=0.2,
              progress=False, device="cpu")
    raised_at = time.monotonic()
    killer.join()
    assert "killed_at" in seen, "no worker was killed within 120 s"
    assert raised_at - seen["killed_at"] < 30, f"the death was reported {raised_at - seen['killed_at']:.0f} s late"
    kept = load_checkpoint(checkpoint)
    assert kept["step"] >= seen["step"] and len(kept["records"]) >= seen["records"]
    resumed = train("async_ddpg", steps=kept["step"] + 1500, seed=0, workers=2, checkpoint=checkpoint,
                    progress=False, device="cpu")
    assert resumed.record["step"].iloc[: len(kept["records"])].tolist() == [row[4] for row in kept["records"]]
    assert load_checkpoint(checkpoint)["step"] >= kept["step"] + 1000


def die_holding_the_step_counter(rank: int, setup: WorkerSetup) -> None:
    """A worker killed inside its count of T: it dies holding T's lock, and the other waits on it."""
    with setup.counter.get_lock():
        setup.counter.value += 1
        os.kill(os.getpid(), signal.SIGKILL)


@pytest.mark.timeout(120)  # before the parent read T without its lock, it waited here forever
def test_a_worker_killed_holding_the_step_counter_is_reported_and_checkpointed(tmp_path):
    """The race that a kill at a random moment hits now and then (a CI run hung on it), made certain:
    the parent still reports the death and checkpoints the one step counted."""
    agent = AsyncDDPG("reacher/PlanarReacher-v0", Hyperparameters(workers=2), device="cpu")
    checkpoint = tmp_path / "locked.pt"
    with pytest.raises(RuntimeError, match="died with exit code -9"):
        run_workers(agent.name, die_holding_the_step_counter, agent.networks, agent.env_id, {}, agent.hp, 0,
                    total_steps=1000, checkpoint=checkpoint, progress=False)
    assert load_checkpoint(checkpoint)["step"] == 1


@pytest.mark.parametrize("kwargs, message", [
    ({"algorithm": "ppo"}, "unknown algorithm 'ppo'"),
    ({"algorithm": "ddpg", "steps": 0}, "steps=0"),
    ({"algorithm": "ddpg", "learning_rate": 1.0}, "unknown hyperparameter 'learning_rate'"),
    ({"algorithm": "async_ddpg", "device": "cuda:0"}, "device="),
])
def test_bad_training_arguments_are_clear_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        train(progress=False, **kwargs)


def test_seeded_baseline_is_reproducible():
    a = train("ddpg", steps=600, seed=5, progress=False, device="cpu", **SHORT)
    b = train("ddpg", steps=600, seed=5, progress=False, device="cpu", **SHORT)
    np.testing.assert_array_equal(a.record["return"], b.record["return"])


@pytest.mark.parametrize("algorithm, overrides", [
    ("ddpg", {}),
    ("distributed_ddpg", {"workers": 2, "schedule": "lockstep"}),
    ("async_ddpg", {"workers": 2, "schedule": "processes"}),
])
def test_the_training_wall_time_counts_the_steps_after_the_last_finished_episode(algorithm, overrides):
    """A run's wall time is its clock's, not its last finished episode's, which it was before (an
    end-to-end smoke run's 1 500 steps, 500 of them updates after its one finished episode, counted
    as 8 of their 69 s; this test failed 3 of 3 on that code). Episodes of 500 steps: 1 200 steps end
    inside one, and two workers share them however their processes race, so one of them runs 600
    and finishes an episode (with 1 000-step episodes, CI's worker processes once split them 600
    and 600 and recorded none)."""
    started = time.monotonic()
    result = train(algorithm, steps=1200, seed=0, progress=False, device="cpu", max_episode_steps=500, **overrides)
    elapsed = time.monotonic() - started
    assert len(result.record) >= 1, result.record
    last_row = result.record.iloc[-1]
    assert last_row["wall_time"] < result.wall_time <= elapsed
