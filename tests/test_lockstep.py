"""The lockstep schedule of the parallel variants: reproducible, equal to the process schedule with
one worker, resumable exactly, and kept apart from the process schedule's runs and keys."""

import os
import signal
import threading

import pytest
import torch

from reacher.learning.checkpoints import check_resumable, load_checkpoint
from reacher.experiments import run_specs
from reacher.profiles import get_hyperparameters, get_profile
from reacher.learning.training import train

pytestmark = pytest.mark.usefixtures("one_thread")
COLUMNS = ["episode", "success", "return", "length", "step", "worker"]  # the record less its wall time
VARIANTS = ["distributed_ddpg", "async_ddpg"]


def assert_same_networks(a: torch.nn.Module, b: torch.nn.Module) -> None:
    for (name, pa), pb in zip(a.named_parameters(), b.parameters()):
        torch.testing.assert_close(pa, pb, rtol=0, atol=0, msg=name)


@pytest.mark.parametrize("algorithm", VARIANTS)
def test_the_same_seed_twice_gives_identical_actors_and_records(algorithm):
    runs = [train(algorithm, steps=5_000, workers=16, seed=0, schedule="lockstep", progress=False, device="cpu")
            for _ in range(2)]
    assert_same_networks(runs[0].actor, runs[1].actor)
    assert_same_networks(runs[0].critic, runs[1].critic)
    assert runs[0].record[COLUMNS].equals(runs[1].record[COLUMNS]) and len(runs[0].record) >= 5
    assert runs[0].record["worker"].nunique() >= 3
    # another seed is another run
    other = train(algorithm, steps=5_000, workers=16, seed=1, schedule="lockstep", progress=False, device="cpu")
    assert not other.record[COLUMNS].equals(runs[0].record[COLUMNS])


@pytest.mark.usefixtures("no_orphans")
@pytest.mark.parametrize("algorithm", VARIANTS)
@pytest.mark.parametrize("env_id", ["reacher/PlanarReacher-v0", "reacher/PixelPlanarReacher-v0"])
def test_with_one_worker_the_lockstep_schedule_is_the_process_schedule(algorithm, env_id, tmp_path):
    """The same episodes, the same number of updates and the same networks after them, to the bit:
    one worker in lockstep computes what one worker process does (on frames too: the process
    schedule's float frame and the lockstep's uint8 batch reach the convolutions in one layout,
    ``tests/test_pixels.py``)."""
    steps = 2_000 if env_id.endswith("PlanarReacher-v0") and "Pixel" not in env_id else 300
    kwargs = dict(steps=steps, seed=3, workers=1, max_episode_steps=60, progress=False, device="cpu")
    lockstep = train(algorithm, env_id, schedule="lockstep", checkpoint=tmp_path / "lockstep.pt", **kwargs)
    processes = train(algorithm, env_id, schedule="processes", checkpoint=tmp_path / "processes.pt", **kwargs)
    assert len(lockstep.record) >= 4
    assert lockstep.record[COLUMNS].equals(processes.record[COLUMNS])
    assert_same_networks(lockstep.actor, processes.actor)
    assert_same_networks(lockstep.critic, processes.critic)
    a, b = load_checkpoint(tmp_path / "lockstep.pt"), load_checkpoint(tmp_path / "processes.pt")
    assert a["updates"] == b["updates"] >= steps // 5
    for name in ("actor_target", "critic_target"):
        for key, value in a["networks"][name].items():
            torch.testing.assert_close(value, b["networks"][name][key], rtol=0, atol=0)


@pytest.mark.parametrize("algorithm", ["distributed_ddpg"])
def test_a_run_cut_in_the_middle_of_a_round_and_resumed_equals_one_run(algorithm, tmp_path):
    """3 workers, 1 001 steps: the budget falls inside a round. Going on to 2 000 from that
    checkpoint gives exactly the networks and records of one run of 2 000 steps. (Not so for the
    asynchronous variant: its listing updates on a partial buffer when T reaches the budget, so a
    shorter run's end is an update the longer run does not make; the Ctrl-C test below resumes it.)"""
    kwargs = dict(seed=5, workers=3, max_episode_steps=80, schedule="lockstep", progress=False, device="cpu")
    first = train(algorithm, steps=1_001, checkpoint=tmp_path / "run.pt", **kwargs)
    saved = load_checkpoint(tmp_path / "run.pt")
    assert saved["step"] == 1_001 and saved["workers"]["round"]["next_rank"] == 1_001 % 3
    assert first.record["step"].max() <= 1_001
    resumed = train(algorithm, steps=2_000, checkpoint=tmp_path / "run.pt", **kwargs)
    whole = train(algorithm, steps=2_000, **kwargs)
    assert resumed.record[COLUMNS].equals(whole.record[COLUMNS])
    assert_same_networks(resumed.actor, whole.actor)
    assert_same_networks(resumed.critic, whole.critic)


def test_ctrl_c_checkpoints_between_turns_and_the_resumed_run_equals_one_run(tmp_path):
    """A real SIGINT in the middle of training: the run raises KeyboardInterrupt after saving a
    checkpoint of whole turns, and going on from it gives exactly the uninterrupted run."""
    kwargs = dict(steps=12_000, seed=1, workers=4, schedule="lockstep", progress=False, device="cpu")
    timer = threading.Timer(2.0, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            train("async_ddpg", checkpoint=tmp_path / "run.pt", **kwargs)
    finally:
        timer.cancel()
    saved = load_checkpoint(tmp_path / "run.pt")
    assert 0 < saved["step"] < 12_000
    resumed = train("async_ddpg", checkpoint=tmp_path / "run.pt", **kwargs)
    whole = train("async_ddpg", **kwargs)
    assert resumed.record[COLUMNS].equals(whole.record[COLUMNS])
    assert_same_networks(resumed.actor, whole.actor)


def test_bad_schedules_and_mixed_checkpoints_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match=r"schedule='threads'.*'processes', 'lockstep'"):
        train("async_ddpg", steps=100, schedule="threads", progress=False)
    with pytest.raises(ValueError, match="no vector entry point"):
        train("async_ddpg", "reacher/DartReacher-v0", steps=100, workers=2, schedule="lockstep", progress=False)
    with pytest.raises(ValueError, match="device='cuda'.*schedule='lockstep'"):
        from reacher.learning.algorithms import AsyncDDPG

        AsyncDDPG("reacher/PlanarReacher-v0", get_hyperparameters(workers=2), device="cuda")
    train("distributed_ddpg", steps=200, workers=2, schedule="lockstep", checkpoint=tmp_path / "run.pt", progress=False)
    with pytest.raises(ValueError, match="written by the lockstep schedule"):
        train("distributed_ddpg", steps=400, workers=2, checkpoint=tmp_path / "run.pt", progress=False)
    with pytest.raises(ValueError, match="parallel_schedule='threads'"):
        get_profile("quick", parallel_schedule="threads")


def test_either_schedule_refuses_the_others_checkpoint_and_other_hyperparameters():
    hp = get_hyperparameters(workers=2)
    check_resumable({"hyperparameters": hp}, None, "processes", hp)  # written before lockstep existed
    check_resumable({"schedule": "lockstep", "hyperparameters": hp}, None, "lockstep", hp)
    with pytest.raises(ValueError, match="written by the processes schedule; it cannot resume a lockstep run"):
        check_resumable({"hyperparameters": hp}, None, "lockstep", hp)
    with pytest.raises(ValueError, match="lockstep schedule; it cannot resume a run of worker processes"):
        check_resumable({"schedule": "lockstep", "hyperparameters": hp}, None, "processes", hp)
    with pytest.raises(ValueError, match="written with"):
        check_resumable({"hyperparameters": get_hyperparameters(workers=3)}, None, "processes", hp)


def test_the_runner_gives_a_lockstep_run_one_core_and_the_full_profile_uses_it():
    quick, full = get_profile("quick"), get_profile("full")
    (processes,), (lockstep,) = (run_specs("physical_async_ddpg", quick)[:1],
                                 run_specs("physical_async_ddpg_lockstep", quick)[:1])
    assert (processes.cores, lockstep.cores) == (16, 1)
    assert lockstep.config["hyperparameters"]["schedule"] == "lockstep" and processes.key != lockstep.key
    for name in ("physical_distributed_ddpg", "physical_async_ddpg", "endtoend_async_ddpg",
                 "endtoend_distributed_ddpg"):
        spec = run_specs(name, full, device="cuda")[0]
        assert spec.config["hyperparameters"]["schedule"] == "lockstep" and spec.cores == 1, name
        assert spec.config["device"] == "cuda"  # one process can use a GPU; worker processes cannot
    assert run_specs("physical_async_ddpg", quick, device="cuda")[0].config["device"] == "cpu"


@pytest.mark.parametrize("algorithm", VARIANTS)
def test_the_parallel_variants_from_frames_share_one_encoder_trained_by_the_critic_and_replay_frames(
        algorithm, tmp_path):
    """Beyond the thesis, end to end: with ``encoder="shared"`` one conv front serves actor and
    critic, the critic's loss alone trains it (the actor reads it detached: its optimiser holds
    none of it), and per-worker replay keeps uint8 frames. A run cut at 150 steps and resumed is
    the same run as one of 300 steps, its frame memories included."""
    kwargs = dict(seed=2, workers=2, max_episode_steps=40, schedule="lockstep", progress=False, device="cpu",
                  encoder="shared", worker_replay=500, trunk_features=16, centred_input=True, batch_size=8,
                  conv_layers=((8, 4, 4), (8, 3, 2)))
    env = "reacher/PixelPlanarReacher-v0"
    train(algorithm, env, steps=150, checkpoint=tmp_path / "run.pt", **kwargs)
    saved = load_checkpoint(tmp_path / "run.pt")
    memory = saved["workers"]["workers"][0]["memory"]
    assert memory["size"] > 0 and memory["frame_shape"] == (64, 64, 1)
    resumed = train(algorithm, env, steps=300, checkpoint=tmp_path / "run.pt", **kwargs)
    whole = train(algorithm, env, steps=300, **kwargs)
    assert resumed.record[COLUMNS].equals(whole.record[COLUMNS])
    assert_same_networks(resumed.actor, whole.actor)
    assert_same_networks(resumed.critic, whole.critic)
    # the front is one module, moved by the critic's updates from where it started
    from reacher.learning.algorithms.workers import SharedNetworks
    from reacher.registry import make_env

    space = make_env(env).observation_space
    hp = get_hyperparameters(**{k: v for k, v in kwargs.items() if k not in ("seed", "progress", "device")})
    fresh = SharedNetworks(space, 2, hp, seed=2, processes=False)
    assert fresh.actor.front is fresh.critic.front
    front_ids = {id(p) for p in fresh.actor.front.parameters()}
    assert not front_ids & {id(p) for group in fresh.actor_optimizer.param_groups for p in group["params"]}
    assert front_ids <= {id(p) for group in fresh.critic_optimizer.param_groups for p in group["params"]}
    trained = dict(whole.critic.named_parameters())
    moved = [name for name, p in fresh.critic.named_parameters()
             if name.startswith("front.") and not torch.equal(p, trained[name])]
    assert moved
    for name, p in whole.actor.named_parameters():
        if name.startswith("front."):
            torch.testing.assert_close(p, trained[name], rtol=0, atol=0)
