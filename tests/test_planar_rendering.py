"""The two renderers of the planar reacher, held together, and the fixed background pattern.

Tolerance: both frames are thresholded at half intensity and compared as foreground masks; on
300 random states every frame's IoU is at least 0.9 and the mean absolute difference over all
pixels is below 1 grey level of 255 (measured: IoU >= 0.92, mean 0.98; mean difference 0.16).
"""

import numpy as np
import pytest
import torch

from reacher.envs.kinematics import forward_kinematics, sample_starts

from reacher.envs.planar import PlanarReacherEnv
from reacher.envs.planar_rendering import (
    NOISE_GRAY, TARGET_GRAY, FastRenderer, MatplotlibRenderer, noise_pattern,
)


def random_states(n, seed=0):
    rngs = [np.random.default_rng([seed, i]) for i in range(n)]
    return sample_starts(rngs)


def iou(a, b):
    a, b = a > 127, b > 127
    return (a & b).sum(axis=(1, 2)) / np.maximum((a | b).sum(axis=(1, 2)), 1)


@pytest.mark.parametrize("noise", [False, True])
def test_fast_renderer_agrees_with_matplotlib(noise):
    angles, target = random_states(300)
    reference = MatplotlibRenderer(64, noise).render(angles, target)
    fast = FastRenderer(64, noise).render(angles, target)
    assert reference.shape == fast.shape == (300, 64, 64) and fast.dtype == np.uint8
    assert iou(reference, fast).min() >= 0.9
    assert np.abs(reference.astype(int) - fast).mean() < 1.0


def test_fast_renderer_same_on_torch_and_numpy():
    angles, target = random_states(100, seed=1)
    numpy_frames = FastRenderer(64, True).render(angles, target)
    torch_frames = FastRenderer(64, True, device="cpu").render(torch.as_tensor(angles), torch.as_tensor(target))
    np.testing.assert_array_equal(torch_frames.numpy(), numpy_frames)


def test_scene_is_where_the_state_says():
    angles = np.array([[0.0, np.pi / 2]])  # elbow at (0.45, 0), gripper at (0.45, 0.45)
    target = np.array([[-0.5, -0.5]])
    frame = FastRenderer(64).render(angles, target)[0]
    to_pixel = lambda x, y: (int((1 - y) * 32), int((x + 1) * 32))  # noqa: E731
    assert frame[to_pixel(0.45, 0.3)] == 255  # on the second segment
    assert frame[to_pixel(0.2, 0.0)] == 255  # on the first segment
    assert abs(int(frame[to_pixel(-0.5, -0.5)]) - round(255 * TARGET_GRAY)) <= 1  # star centre
    assert frame[to_pixel(-0.5, 0.5)] == 0  # empty quadrant
    _, gripper = forward_kinematics(angles)
    assert frame[to_pixel(*(gripper[0] + 0.1))] == 0


@pytest.mark.parametrize("renderer", ["fast", "matplotlib"])
def test_noise_pattern_identical_on_every_frame(renderer):
    env = PlanarReacherEnv(observation="pixels", background_noise=True, renderer=renderer)
    frames = [env.reset(seed=seed)[0][:, :, 0] for seed in range(20)]
    pattern = noise_pattern() > 0
    assert 0.02 < pattern.mean() < 0.1
    # away from arm and target, every frame shows exactly the pattern
    for frame in frames:
        background = frame == round(255 * NOISE_GRAY)
        assert (background & pattern).sum() >= 0.9 * pattern.sum()
    stacked = np.stack(frames)
    always_bright = (stacked == 255).all(axis=0)
    rows, cols = np.mgrid[:64, :64]
    always_bright &= np.hypot(rows + 0.5 - 32, cols + 0.5 - 32) > 3  # the base dot is in every frame
    assert np.array_equal(always_bright & pattern, always_bright)  # nothing else is bright in every frame


def test_pixels_without_noise_have_black_background():
    env = PlanarReacherEnv(observation="pixels")
    frame = env.reset(seed=0)[0]
    assert frame.shape == (64, 64, 1)
    assert (frame == 0).mean() > 0.9
