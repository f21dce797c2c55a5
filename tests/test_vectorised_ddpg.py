"""The vectorised learner (beyond the thesis): its replay memory's n-step rows, an exact resume,
its keypoint encoder, and its first updates on the real batched arms."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from reacher.learning.algorithms import VectorisedDDPG
from reacher.learning.networks import KeypointFront
from reacher.learning.replay import VectorReplayBuffer
from reacher.learning.training import train
from reacher.profiles import VECTOR_LEARNER, VECTOR_PIXEL_LEARNER, get_hyperparameters

STATES, PIXELS = "reacher/PlanarReacher-v0", "reacher/PixelPlanarReacher-v0"


def brute_force_row(rewards, terminated, ended, t, arm, n, gamma):
    """G, the bootstrap step and c of the row (t, arm), summed step by step."""
    total = 0.0
    for k in range(n):
        total += gamma ** k * rewards[t + k, arm]
        if ended[t + k, arm] or k == n - 1:
            return total, t + k, gamma ** (k + 1) * (1.0 - terminated[t + k, arm])


def test_vector_replay_rows_sum_n_rewards_and_stop_at_an_episodes_end():
    """Every drawn row's return, bootstrap observation and discount equal a step-by-step sum that
    stops where the arm's episode terminated (c = 0) or was truncated (c = γ^m), and the ring,
    once full, never draws a row whose n steps cross its write position."""
    rng = np.random.default_rng(0)
    steps, arms, n, gamma = 12, 3, 3, 0.9
    memory = VectorReplayBuffer(steps * arms, arms, (1,), torch.float32, 2, n, gamma,
                                generator=torch.Generator().manual_seed(1))
    written = 20  # more than the ring holds: the first 8 steps are overwritten
    rewards = rng.normal(size=(written, arms))
    terminated = rng.uniform(size=(written, arms)) < 0.15
    truncated = (rng.uniform(size=(written, arms)) < 0.15) & ~terminated
    labels = np.arange(arms, dtype=np.float32)[:, None]  # observation 10 t + arm, s' 10 t + arm + 0.5
    for t in range(written):
        memory.add(10 * t + labels, np.zeros((arms, 2)), rewards[t], 10 * t + labels + 0.5, terminated[t], truncated[t])
    observations, _, returns, bootstrap, continuations = memory.sample(500)
    drawn = observations[:, 0].round().long()
    assert set((drawn // 10).tolist()) == set(range(written - steps, written - n + 1))
    for label, g, b, c in zip(drawn.tolist(), returns.tolist(), bootstrap[:, 0].tolist(), continuations.tolist()):
        t, arm = divmod(label, 10)
        expected_g, expected_step, expected_c = brute_force_row(rewards, terminated, terminated | truncated, t, arm,
                                                                n, gamma)
        assert g == pytest.approx(expected_g, abs=1e-5) and c == pytest.approx(expected_c, abs=1e-6), (t, arm)
        assert b == 10 * expected_step + arm + 0.5, (t, arm)
    with pytest.raises(ValueError, match="replay_size=6 holds 2 steps of 3 arms"):
        VectorReplayBuffer(6, 3, (1,), torch.float32, 2, 3, gamma)


def test_the_keypoint_encoder_finds_a_bright_dot_where_it_is():
    """A channel that answers brightness puts its keypoint on the frame's one bright dot: the
    features are positions in the image (x to the right, y down, both in [-1, 1])."""
    hp = get_hyperparameters(**VECTOR_PIXEL_LEARNER)
    front = KeypointFront((64, 64, 1), ((1, 4, 4),), centred=False)
    with torch.no_grad():
        front.net[0].weight.fill_(1.0)
        front.net[0].bias.fill_(0.0)
        front.log_temperature.fill_(np.log(0.05))
    frames = torch.zeros(2, 64, 64, 1, dtype=torch.uint8)
    frames[0, 8:12, 50:54] = 255   # up and to the right
    frames[1, 40:44, 20:24] = 255  # down and to the left
    points = front(frames)
    assert points.shape == (2, 2)
    assert points[0, 0] > 0.4 and points[0, 1] < -0.4, points
    assert points[1, 0] < -0.2 and points[1, 1] > 0.1, points
    assert hp.conv_output == "keypoints"


PLAIN = {**VECTOR_PIXEL_LEARNER, "reconstruction_weight": 0.0, "trunk_features": 50}
"""The pixel learner without the spatial autoencoder's loss (no decoder), with a trunk."""


@pytest.mark.parametrize("env_id, values", [(STATES, VECTOR_LEARNER), (PIXELS, VECTOR_PIXEL_LEARNER),
                                            (PIXELS, PLAIN)], ids=["states", "pixels", "pixels-plain"])
def test_the_vectorised_learner_resumes_exactly(tmp_path, one_thread, env_id, values):
    """A run stopped between vector steps goes on exactly as one that did not stop: the arms and
    their generators, the replay rings, the networks (the frame decoder too), the optimisers and
    the noise."""
    short = {**values, "num_envs": 8, "warmup_steps": 400, "batch_size": 16, "replay_size": 4000,
             "max_episode_steps": 60}
    straight = train("vectorised_ddpg", env_id, steps=1200, seed=2, progress=False, device="cpu", **short)
    checkpoint = tmp_path / "vector.pt"
    train("vectorised_ddpg", env_id, steps=800, seed=2, progress=False, device="cpu", checkpoint=checkpoint, **short)
    resumed = train("vectorised_ddpg", env_id, steps=1200, seed=2, progress=False, device="cpu", checkpoint=checkpoint,
                    **short)
    columns = ["episode", "success", "return", "length", "step", "worker"]
    assert len(straight.record) > 8 * (1200 // 8 // 60) - 8  # the arms' episodes, truncated at 60 steps or won
    assert resumed.record[columns].equals(straight.record[columns])
    for a, b in zip([*straight.actor.parameters(), *straight.critic.parameters()],
                    [*resumed.actor.parameters(), *resumed.critic.parameters()]):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    fresh = train("vectorised_ddpg", env_id, steps=400, seed=2, progress=False, device="cpu", **short)
    moved = max(float((a - b).abs().max()) for a, b in zip(straight.critic.parameters(), fresh.critic.parameters()))
    assert moved > 1e-4  # the updates after the warm-up moved the critics


def test_the_vectorised_learner_refuses_an_environment_it_cannot_batch():
    with pytest.raises(ValueError, match="env_id='reacher/DartReacher-v0', expected one of"):
        VectorisedDDPG("reacher/DartReacher-v0", get_hyperparameters(**VECTOR_LEARNER))
    with pytest.raises(ValueError, match="reconstruction_weight=1.0 redraws frames; reacher/PlanarReacher-v0 gives"):
        VectorisedDDPG(STATES, get_hyperparameters(**VECTOR_LEARNER, reconstruction_weight=1.0))


def test_the_frame_decoder_learns_to_redraw_frames_better_than_their_mean(one_thread):
    """The spatial autoencoder's decoder, trained with its keypoint encoder on frames of the real
    arm, redraws held-out frames (pooled to 32 × 32) with less error than the mean frame does: the
    loss the option adds to the critic's is one that training lowers (measured here: 0.0096 against
    the mean frame's 0.0107, a ratio of 0.90).
    Deterministic (seeded frames and networks): only floating-point differences between machines
    move it. 300 Adam steps on 64 frames, about 10 s on one core."""
    from reacher.envs.kinematics import sample_starts
    from reacher.envs.planar_rendering import FastRenderer
    from reacher.learning.networks import FrameDecoder

    def frames(count, seed):
        angles, target = sample_starts([np.random.default_rng([seed, i]) for i in range(count)])
        return torch.as_tensor(FastRenderer(64).render(angles, target)[..., None])

    torch.manual_seed(0)
    encoder = KeypointFront((64, 64, 1), ((16, 4, 4), (16, 3, 1)), centred=True, temperature=0.05)
    decoder = FrameDecoder(encoder.features, (64, 64, 1))
    optimiser = torch.optim.Adam([*encoder.parameters(), *decoder.parameters()], lr=1e-3)
    held_out = frames(256, 99)
    for step in range(300):
        batch = frames(64, 1000 + step)
        loss = decoder.loss(encoder(batch), batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    pooled = FrameDecoder.pooled(held_out)
    mean_frame_error = float(((pooled - pooled.mean(0)) ** 2).mean())
    with torch.no_grad():
        redrawn_error = float(decoder.loss(encoder(held_out), held_out))
    assert redrawn_error < mean_frame_error, (redrawn_error, mean_frame_error)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_the_vectorised_learner_trains_on_cuda():
    """Networks and replay memory on the GPU; the actor comes back to the CPU for its test."""
    short = {**VECTOR_PIXEL_LEARNER, "num_envs": 16, "warmup_steps": 320, "batch_size": 64, "replay_size": 8000}
    agent = VectorisedDDPG(PIXELS, get_hyperparameters(**short), seed=0, device="cuda")
    agent.learn(1600, progress=False)
    assert agent.memory.observations.device.type == "cuda" and agent.updates > 0
    actions = agent.actor_cpu()(torch.zeros(4, 64, 64, 1, dtype=torch.uint8))
    assert actions.shape == (4, 2) and torch.isfinite(actions).all()


def test_angle_features_have_no_jump_where_an_angle_wraps():
    """Two states a hundredth of a radian apart across θ1 = ±π are +1 and −1 apart in the raw state,
    and a hundredth apart in (cos, sin); the target passes through unchanged."""
    from reacher.learning.networks import AngleFeatures

    eps = 0.005 / np.pi
    states = torch.tensor([[1.0 - eps, 0.3, 0.2, -0.4], [-1.0 + eps, 0.3, 0.2, -0.4]])
    features = AngleFeatures()(states)
    assert float((states[0] - states[1]).abs().max()) > 1.9
    assert float((features[0] - features[1]).norm()) == pytest.approx(0.01, abs=1e-4)
    torch.testing.assert_close(features[:, 4:], states[:, 2:])
