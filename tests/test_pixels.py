"""Thesis 6.3, learning from pixels alone: the pixel-only models, the memories they learn from, and
the DDPG variants end to end on frames."""

import numpy as np
import pytest
import torch

from reacher.learning.algorithms.drq_ddpg import random_shift
from reacher.learning.networks import ConvFront
from reacher.profiles import StateModelConfig
from reacher.representations import MemorySpec, RandomActionMemory, heldout_errors, pretrain
from reacher.learning.training import train
from reacher.registry import make_env

pytestmark = pytest.mark.usefixtures("no_orphans")


@pytest.fixture(scope="module")
def memory(tmp_path_factory):
    spec = MemorySpec(episodes=20, steps=200, heldout_episodes=4, seed=5)
    return RandomActionMemory.load_or_build(spec, tmp_path_factory.mktemp("memories"), progress=False)


def test_pairs_are_the_transitions_whose_next_frame_follows_them(memory):
    pairs = memory.pair_indices(memory.train_indices)
    steps = memory.spec.steps
    assert not np.any(pairs % steps == steps - 1)  # never an episode slot's last step
    np.testing.assert_array_equal(memory.next_states[pairs], memory.states[pairs + 1])
    batch = memory.batch(pairs[:7], next_frames=True)
    np.testing.assert_array_equal(batch["next_frames"], memory.frames[np.sort(pairs[:7]) + 1])
    # a slot that started a new episode (the arm reached the target) is no pair: make one
    unmatched = np.flatnonzero(~np.all(memory.next_states[:-1] == memory.states[1:], axis=1))
    assert set(unmatched) >= set(np.arange(steps - 1, len(memory) - 1, steps))
    assert not set(unmatched) & set(memory.pair_indices(np.arange(len(memory) - 1)))


def test_a_dart_memory_holds_colour_frames_of_its_random_episodes(tmp_path):
    memory = RandomActionMemory.load_or_build(MemorySpec(episodes=2, steps=50, heldout_episodes=1, seed=2, env="dart"),
                                              tmp_path, progress=False)
    assert memory.frames.shape == (150, 64, 64, 3) and memory.channels == 3 and memory.mean_frame.shape == (64, 64, 3)
    # the arm moves under random torques: frames differ along an episode, and the states follow DART's
    assert np.mean(memory.frames[0] != memory.frames[49]) > 0.001
    assert np.abs(memory.states[:, :2]).max() <= 1.0 and np.abs(memory.actions).max() <= 1.0


def test_full_autoencoder_reconstructs_held_out_frames_better_than_the_mean_frame(memory, one_thread):
    """300 batches of 50 on 20 random episodes of 200 steps (mean removal). Calibrated (one
    thread, seeds 0–2): held-out MSE 0.0104–0.0106 against the mean frame's 0.0137, so the bar
    (0.9 of the mean frame's) leaves 14 % to the worst seed; seeded and single-threaded, the run is
    the same whether the machine is idle or busy (false failures: 0 in those 3 seeds). A model
    that learnt nothing draws the mean frame and fails."""
    result = pretrain("pixel_autoencoder", memory, 300, seed=0, mean_removal=True, progress=False, device="cpu",
                      config=StateModelConfig(batch_size=50))
    errors = heldout_errors(result.model, memory)
    assert errors["reconstruction_mse"] < 0.9 * errors["mean_frame_mse"], errors


def test_the_forward_models_teacher_stays_frozen_and_sets_its_targets(memory, one_thread):
    teacher = pretrain("pixel_autoencoder", memory, 5, seed=0, mean_removal=True, progress=False, device="cpu").model
    before = {k: v.clone() for k, v in teacher.state_dict().items()}
    forward = pretrain("pixel_forward", memory, 5, seed=0, progress=False, device="cpu", teacher=teacher).model
    for name, value in forward.teacher.state_dict().items():
        assert torch.equal(value, before[name]), name
    assert not forward.teacher.training and forward.code_dim == 30
    errors = heldout_errors(forward, memory)
    assert errors["next_code_mse"] > 0 and errors["unchanged_code_mse"] >= 0


def test_random_shift_moves_each_frame_by_at_most_its_padding():
    frames = torch.zeros(64, 64, 64, 1, dtype=torch.uint8)
    frames[:, 30, 20, 0] = 255  # one bright pixel, far from the edges
    shifted = random_shift(frames, torch.Generator().manual_seed(0))
    rows, columns = (shifted[..., 0] == 255).nonzero()[:, 1], (shifted[..., 0] == 255).nonzero()[:, 2]
    assert len(rows) == 64  # the pixel survives in every frame, moved
    assert (rows - 30).abs().max() <= 4 and (columns - 20).abs().max() <= 4
    assert len(set(zip(rows.tolist(), columns.tolist()))) > 20  # offsets differ from frame to frame
    assert torch.equal(random_shift(frames, torch.Generator(), pad=0), frames.float())


def test_the_conv_front_gives_the_same_features_for_a_frame_however_it_is_passed(one_thread):
    """uint8 or float, alone or as a batch of one: bit for bit the same features. The process
    schedule acts on one float frame, the lockstep schedule on a uint8 batch; before the front fixed
    the layout these took different oneDNN kernels on AVX-512 and came out 2e-10 apart."""
    env = make_env("reacher/PixelPlanarReacher-v0", 60)
    frame, _ = env.reset(seed=3)
    front = ConvFront(env.observation_space.shape)
    with torch.no_grad():
        single = front(torch.as_tensor(frame, dtype=torch.float32))
        for passed in (torch.as_tensor(frame), torch.as_tensor(frame[None])[0], torch.as_tensor(frame[None]),
                       torch.as_tensor(frame[None], dtype=torch.float32)):
            features = front(passed)
            assert torch.equal(features.reshape(single.shape), single), (passed.dtype, tuple(passed.shape))
    assert single.shape == (front.features,) and single.abs().sum() > 0


def test_the_baseline_learns_from_frames_and_resumes_exactly(tmp_path, one_thread):
    """End to end on ``reacher/PixelPlanarReacher-v0``: the actor and the critic have conv fronts,
    the replay memory keeps uint8 frames, the networks move, and a run stopped where an episode
    ended goes on exactly as one that did not stop (replay frames, networks, noise, generators)."""
    short = {"max_episode_steps": 100, "warmup_steps": 100, "batch_size": 8}
    straight = train("ddpg", "reacher/PixelPlanarReacher-v0", steps=300, seed=1, progress=False, device="cpu", **short)
    split = int(straight.record["step"].iloc[1])  # where the second episode ended, past the warm-up
    assert 100 < split < 300
    checkpoint = tmp_path / "pixels.pt"
    train("ddpg", "reacher/PixelPlanarReacher-v0", steps=split, seed=1, progress=False, device="cpu",
          checkpoint=checkpoint, **short)
    resumed = train("ddpg", "reacher/PixelPlanarReacher-v0", steps=300, seed=1, progress=False, device="cpu",
                    checkpoint=checkpoint, **short)
    assert straight.actor.front is not None and straight.critic.front is not None
    columns = ["episode", "success", "return", "length", "step"]
    assert resumed.record[columns].equals(straight.record[columns])
    for a, b in zip(straight.actor.parameters(), resumed.actor.parameters()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    fresh = train("ddpg", "reacher/PixelPlanarReacher-v0", steps=100, seed=1, progress=False, device="cpu", **short)
    moved = max(float((a - b).detach().abs().max())
                for a, b in zip(straight.actor.parameters(), fresh.actor.parameters()))
    assert moved > 1e-4  # 200 updates changed the actor


def test_drq_refuses_an_environment_without_frames():
    with pytest.raises(ValueError, match="drq_ddpg augments frames"):
        train("drq_ddpg", steps=10, progress=False, device="cpu")
