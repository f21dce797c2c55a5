"""Beyond the thesis: inverting gradients at the action bounds, replay for the parallel variants
(lockstep), and Stable-Baselines3's TD3 and SAC trained and resumed as our runs are."""

import tempfile

import numpy as np
import pytest
import torch

from reacher.learning.checkpoints import load_checkpoint
from reacher.learning.networks import Actor, Critic, InvertingGradients
from reacher.learning.replay import ReturnReplayBuffer
from reacher.learning.sb3_baseline import train_sb3
from reacher.learning.training import train
from reacher.reporting.success import reach_verdicts

pytestmark = pytest.mark.usefixtures("one_thread")
COLUMNS = ["episode", "success", "return", "length", "step", "worker"]


def test_inverting_gradients_scale_by_the_room_left_and_push_back_from_beyond_a_bound():
    action = torch.tensor([0.5, 0.5, 1.2, -1.0], requires_grad=True)
    # d(loss)/da: −1 asks a descent step to raise the action, +1 to lower it
    InvertingGradients.apply(action).backward(torch.tensor([-1.0, 1.0, -1.0, 1.0]))
    torch.testing.assert_close(action.grad, torch.tensor([-0.25, 0.75, 0.1, 0.0]))


def test_an_inverting_actor_pushed_past_a_bound_stays_at_it_where_a_linear_one_leaves():
    """Gradient steps that always ask for a larger action: a linear actor's output runs off past 1;
    with inverting gradients it settles at the bound. (The tanh actor saturates in the same way,
    but its gradient vanishes there, so it cannot come back: notebook 04's corners.)"""
    outputs = {}
    for kind in ("linear", "inverting"):
        torch.manual_seed(0)
        actor = Actor(4, 2, (16,), output=kind)
        optimiser = torch.optim.Adam(actor.parameters(), lr=1e-2)
        states = torch.randn(64, 4)
        for _ in range(400):
            optimiser.zero_grad()
            (-actor(states).sum()).backward()
            optimiser.step()
        outputs[kind] = actor(states).detach()
    assert outputs["linear"].min() > 2.0
    assert outputs["inverting"].max() < 1.05 and outputs["inverting"].mean() > 0.9


def test_a_return_memory_draws_targets_from_the_target_networks():
    torch.manual_seed(0)
    actor, critic = Actor(3, 2, (8, 8)), Critic(3, 2, (8, 8))
    memory = ReturnReplayBuffer(10, 3, 2, generator=torch.Generator().manual_seed(0))
    for i in range(4):
        memory.add(np.full(3, i), np.zeros(2), float(i), np.full(3, -i), 0.0 if i == 3 else 0.97 ** (i + 1))
    states, actions, targets = memory.sample_targets(32, actor, critic)
    i = states[:, 0]
    bootstrap = torch.stack([torch.full((3,), -float(k)) for k in i])
    continuation = torch.where(i == 3, 0.0, 0.97 ** (i + 1))
    with torch.no_grad():
        expected = i + continuation * critic(bootstrap, actor(bootstrap))
    torch.testing.assert_close(targets, expected)
    assert set(i.tolist()) == {0.0, 1.0, 2.0, 3.0}


@pytest.mark.parametrize("algorithm", ["distributed_ddpg", "async_ddpg"])
def test_parallel_replay_keeps_every_transition_and_changes_what_is_learned(algorithm, tmp_path):
    """Each worker's memory holds its own transitions, all of them but those still in its buffer
    (T in all); the same seed gives the same run twice; and the run is another than the listings'
    without replay."""
    kwargs = dict(steps=3_000, seed=0, workers=4, schedule="lockstep", progress=False, device="cpu")
    replayed = train(algorithm, worker_replay=10_000, checkpoint=tmp_path / "replay.pt", **kwargs)
    again = train(algorithm, worker_replay=10_000, **kwargs)
    plain = train(algorithm, **kwargs)
    saved = load_checkpoint(tmp_path / "replay.pt")
    sizes = [worker["memory"]["size"] for worker in saved["workers"]["workers"]]
    pending = sum(len(worker["buffer"]) for worker in saved["workers"]["workers"]) if algorithm == "async_ddpg" else 0
    assert sum(sizes) + pending == 3_000 and min(sizes) >= 700
    assert replayed.record[COLUMNS].equals(again.record[COLUMNS])
    torch.testing.assert_close(replayed.actor.output.weight, again.actor.output.weight, rtol=0, atol=0)
    assert not torch.allclose(replayed.actor.output.weight, plain.actor.output.weight)


def test_a_replay_run_cut_in_the_middle_of_a_round_and_resumed_equals_one_run(tmp_path):
    """The memories and their generators are in the checkpoint: the resumed run draws what the
    uninterrupted one draws."""
    kwargs = dict(seed=5, workers=3, max_episode_steps=80, schedule="lockstep", worker_replay=5_000,
                  progress=False, device="cpu")
    train("distributed_ddpg", steps=1_001, checkpoint=tmp_path / "run.pt", **kwargs)
    resumed = train("distributed_ddpg", steps=2_000, checkpoint=tmp_path / "run.pt", **kwargs)
    whole = train("distributed_ddpg", steps=2_000, **kwargs)
    assert resumed.record[COLUMNS].equals(whole.record[COLUMNS])
    torch.testing.assert_close(resumed.critic.output.weight, whole.critic.output.weight, rtol=0, atol=0)


def test_replay_where_it_is_not_built_is_a_clear_error():
    with pytest.raises(ValueError, match="worker_replay=100 is built for schedule='lockstep', not 'processes'"):
        train("async_ddpg", steps=100, workers=2, worker_replay=100, progress=False)


@pytest.mark.parametrize("method", ["sb3_td3", "sb3_sac"])
def test_an_sb3_training_resumes_from_its_checkpoint_and_keeps_its_record(method, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where SB3's default logger makes its folders
    first, record, _ = train_sb3(method, "reacher/PlanarReacher-v0", 600, checkpoint=tmp_path / "run.pt",
                                 progress=False, max_episode_steps=100, checkpoint_every_steps=300)
    assert first.num_timesteps == 600 and len(record) >= 6 and record["step"].max() <= 600
    assert load_checkpoint(tmp_path / "run.pt")["step"] == 600
    # the preallocated 1 M transitions, mostly zeros, pickled raw would make it 59 MB
    assert (tmp_path / "run.pt").stat().st_size < 15e6
    resumed, longer, _ = train_sb3(method, "reacher/PlanarReacher-v0", 900, checkpoint=tmp_path / "run.pt",
                                   progress=False, max_episode_steps=100, checkpoint_every_steps=300)
    assert resumed.num_timesteps == 900 and resumed.replay_buffer.size() == 900
    assert (resumed.action_noise is not None) == (method == "sb3_td3")  # TD3's N(0, 0.1) comes back with it
    assert longer.iloc[:len(record)].equals(record) and 600 < longer["step"].iloc[len(record)] <= 700
    assert load_checkpoint(tmp_path / "run.pt")["step"] == 900
    with pytest.raises(ValueError,
                       match=f"written by {method} on reacher/PlanarReacher-v0, not {method} on Pendulum-v1"):
        train_sb3(method, "Pendulum-v1", 1200, checkpoint=tmp_path / "run.pt", progress=False)
    assert not list(tmp_path.glob("SB3-*"))  # a learn() per checkpoint, and no logger folder


def test_a_row_reaches_only_below_the_best_constant_actions_steps_and_off_every_corner():
    import pandas as pd

    from reacher.experiments import EXPERIMENTS

    best = EXPERIMENTS["reference_constant"].label
    table = pd.DataFrame([("fast", 5, 150.0, "0 of 5", ""), ("spins once", 5, 150.0, "1 of 5", ""),
                          ("slow", 5, 500.0, "0 of 5", ""), ("Dart", 3, 150.0, "not checked", ""),
                          ("none yet", 0, float("nan"), "", ""), (best, 5, 390.0, "0 of 1", "reference")],
                         columns=["experiment", "n", "mean steps", "runs at a corner", "verdict"])
    reaches = reach_verdicts(table).set_index("experiment")["reaches"]
    assert reaches["fast"] == "reaches" and reaches[best] == "reference" and reaches["none yet"] == "no runs yet"
    assert reaches["spins once"] == "does not reach: 1 of 5 runs at a corner"
    assert reaches["slow"] == "does not reach: mean steps 500 ≥ the best constant action's 390"
    assert reaches["Dart"] == "does not reach: its corners not checked"


def test_bad_sb3_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="unknown Stable-Baselines3 method 'sb3_ppo'"):
        train_sb3("sb3_ppo", "reacher/PlanarReacher-v0", 100, progress=False)
    with pytest.raises(ValueError, match="steps=0"):
        train_sb3("sb3_td3", "reacher/PlanarReacher-v0", 0, progress=False)
