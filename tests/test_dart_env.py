"""The Dart reacher against the real DART engine (docs/design.md §2.2)."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from reacher.envs.dart import (
    FINGERTIP_COLOR, LINK_COLOR, REACH, SUCCESS_DISTANCE, TARGET_COLOR, TARGET_RADIUS, DartReacherEnv,
)

ENV_ID = "reacher/DartReacher-v0"


@pytest.mark.parametrize("angles, expected", [
    ((0.0, 0.0), (0.21, 0.0)),
    ((math.pi / 2, 0.0), (0.0, 0.21)),
    ((0.0, math.pi / 2), (0.1, 0.11)),
    ((math.pi, math.pi / 2), (-0.1, -0.11)),
])
def test_fingertip_at_known_joint_angles(angles, expected):
    env = DartReacherEnv()
    env.reset(seed=0)
    env.set_state(angles)
    np.testing.assert_allclose(env.fingertip, expected, atol=1e-9)


def test_positive_torque_turns_the_joint_counterclockwise():
    env = DartReacherEnv()
    env.reset(seed=0)
    env.set_state((0.0, 0.0))
    env.step(np.array([1.0, 0.0]))
    assert env.angles[0] > 0.01 and env.velocities[0] > 1.0
    assert env.fingertip[1] > 0  # the arm turns from the x axis towards +y
    env.set_state((0.0, 0.0))
    env.step(np.array([0.0, -0.5]))
    assert env.angles[1] < -0.005 and env.velocities[1] < 0


def test_velocity_decays_under_damping_without_torque():
    env = DartReacherEnv()
    env.reset(seed=0)
    env.set_state((0.0, 0.0), velocities=(5.0, -4.0))
    speeds = []
    for _ in range(30):
        env.step(np.zeros(2))
        speeds.append(np.abs(env.velocities))
    speeds = np.array(speeds)
    assert np.all(np.diff(speeds[:, 0]) < 0)  # monotone decay of the damped shoulder
    assert speeds[-1, 0] < 0.2 * 5.0 and speeds[-1, 1] < 0.2 * 4.0


def test_same_seed_same_trajectory():
    def rollout(seed):
        env = gym.make(ENV_ID)
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        return np.array([env.step(rng.uniform(-1, 1, 2))[0] for _ in range(100)])

    np.testing.assert_array_equal(rollout(3), rollout(3))
    assert not np.array_equal(rollout(3), rollout(4))


def test_reset_state_and_reward():
    env = DartReacherEnv()
    for seed in range(50):
        observation, info = env.reset(seed=seed)
        assert np.abs(env.angles).max() <= 0.01 and np.abs(env.velocities).max() <= 0.005
        assert np.hypot(*env.target) <= TARGET_RADIUS and info["distance"] >= SUCCESS_DISTANCE
        np.testing.assert_allclose(observation[2:], env.target, atol=1e-7)
    rng = np.random.default_rng(0)
    for _ in range(300):
        before = env.distance()
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
        assert -1 <= reward <= 1 and np.sign(reward) == np.sign(before - info["distance"])
        if terminated or truncated:
            env.reset()


def fingertip_by_hand(angles: np.ndarray) -> np.ndarray:
    """The fingertip of reacher2d from its joint angles: links of 0.1 and 0.11 (0.21 in all)."""
    total = angles[0] + angles[1]
    return np.array([0.1 * math.cos(angles[0]) + 0.11 * math.cos(total),
                     0.1 * math.sin(angles[0]) + 0.11 * math.sin(total)])


@pytest.mark.parametrize("angles, velocities, action", [
    ((0.3, 0.9), (0.0, 0.0), (0.5, -0.7)),
    ((-1.2, 2.0), (6.0, -5.0), (1.0, 1.0)),  # a fast arm: the largest changes of distance
])
def test_reward_is_the_formula_for_a_real_step(angles, velocities, action):
    """r = exp(-d_new)·(d_old − d_new) / 0.42 (twice the fingertip's 0.21) for a step DART integrates,
    the distances taken from the joint angles by hand, not from the environment."""
    env = DartReacherEnv()
    env.reset(seed=0)
    target = np.array([-0.12, -0.05])
    env.set_state(angles, velocities, target=target)
    distance_before = float(np.linalg.norm(fingertip_by_hand(env.angles) - target))
    _, reward, _, _, info = env.step(np.array(action))
    distance_after = float(np.linalg.norm(fingertip_by_hand(env.angles) - target))
    assert abs(distance_before - distance_after) > 1e-3  # the arm moved: the normaliser shows
    assert info["distance"] == pytest.approx(distance_after, abs=1e-12)
    assert reward == pytest.approx(math.exp(-distance_after) * (distance_before - distance_after) / 0.42, rel=1e-9)


@pytest.mark.parametrize("distance, succeeds", [(0.024, True), (0.026, False), (0.0249, True), (0.0251, False)])
def test_success_exactly_below_the_success_distance(distance, succeeds):
    """A still arm (no torque, no velocity) with the target ``distance`` from its fingertip:
    success, and termination, exactly when the distance is below 0.025."""
    env = DartReacherEnv()
    env.reset(seed=0)
    direction = np.array([math.cos(1.0), math.sin(1.0)])
    env.set_state((0.4, -0.8), target=fingertip_by_hand(np.array([0.4, -0.8])) + distance * direction)
    _, _, terminated, truncated, info = env.step(np.zeros(2))
    assert info["distance"] == pytest.approx(distance, abs=1e-12)  # the arm stayed where it was
    assert terminated is succeeds and info["is_success"] is succeeds and not truncated


@pytest.mark.parametrize("angles, expected", [
    ((0.5, -0.5), (0.5 / math.pi, -0.5 / math.pi)),
    ((math.pi, -math.pi), (-1.0, -1.0)),  # the range is [-1, 1): π and −π both map to −1
    ((3 * math.pi / 2 + 0.1, -5 * math.pi / 2 - 0.3), (-0.5 + 0.1 / math.pi, -0.5 - 0.3 / math.pi)),
    ((7 * math.pi + 0.2, 20 * math.pi + 1.0), (-1.0 + 0.2 / math.pi, 1.0 / math.pi)),  # many turns
])
def test_observed_angles_are_wrapped_into_minus_one_to_one(angles, expected):
    """DART integrates the joints without bounds; the observation reports θ/π wrapped into [-1, 1)."""
    env = DartReacherEnv()
    env.reset(seed=0)
    env.set_state(angles, target=(0.1, 0.1))
    observation, *_ = env.step(np.zeros(2))
    np.testing.assert_array_equal(env.angles, angles)  # not wrapped in the physics
    np.testing.assert_allclose(observation[:2], expected, atol=1e-6)
    assert np.all(observation[:2] >= -1.0) and np.all(observation[:2] < 1.0)


def test_success_within_the_distance_terminates():
    env = DartReacherEnv()
    env.reset(seed=0)
    env.set_state((0.0, 0.0), target=(REACH - 0.01, 0.0))
    _, _, terminated, truncated, info = env.step(np.zeros(2))
    assert terminated and not truncated and info["is_success"]


def test_truncation_after_the_step_limit():
    env = gym.make(ENV_ID, max_episode_steps=20)
    env.reset(seed=0)
    env.unwrapped.set_state((0.0, 0.0), target=(-0.15, 0.0))
    flags = [env.step(np.zeros(2))[3] for _ in range(20)]
    assert flags == [False] * 19 + [True]


@pytest.mark.parametrize("observation", ["state", "pixels", "both"])
def test_check_env_passes(observation):
    env = gym.make(ENV_ID, observation=observation, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    pixels = obs if observation == "pixels" else obs.get("pixels") if observation == "both" else None
    if pixels is not None:
        assert pixels.shape == (64, 64, 3) and pixels.dtype == np.uint8


def colour_direction(rgb):
    rgb = np.asarray(rgb, dtype=float)
    return rgb / np.linalg.norm(rgb)


@pytest.mark.parametrize("angles, target", [((0.3, 0.9), (-0.12, -0.05)), ((-2.0, 1.5), (0.1, 0.1))])
def test_projected_fingertip_and_target_pixels_have_their_colours(angles, target):
    env = DartReacherEnv(observation="pixels")
    env.reset(seed=0)
    env.set_state(angles, target=target)
    frame = env.step(np.zeros(2))[0]
    renderer = env.pixel_renderer
    for body, colour in ((env.model.fingertip, FINGERTIP_COLOR), (env.model.target.getBodyNode(0), TARGET_COLOR)):
        row, col = renderer.project(np.asarray(body.getWorldTransform().translation())).astype(int)
        pixel = frame[row, col]
        # shading scales the colour; its direction stays (cosine close to 1)
        assert colour_direction(pixel) @ colour_direction(colour) > 0.99, (body.getName(), pixel)
    # the middle of the first link is link-coloured
    row, col = renderer.project(np.array([0.05 * math.cos(angles[0]), 0.05 * math.sin(angles[0]), 0.01])).astype(int)
    assert colour_direction(frame[row, col]) @ colour_direction(LINK_COLOR) > 0.99


def test_pixels_follow_the_arm():
    env = DartReacherEnv(observation="pixels")
    env.reset(seed=0)
    env.set_state((0.0, 0.0))
    first = env.step(np.zeros(2))[0]
    env.set_state((math.pi, 0.0))
    second = env.step(np.zeros(2))[0]
    assert (np.abs(first.astype(int) - second).sum(axis=2) > 30).sum() > 40


@pytest.mark.parametrize("action, message", [
    (np.zeros(3), "shape"), (np.array([np.nan, 0.0]), "NaN"), (np.array([[0.0, 0.0]]), "shape"),
])
def test_wrong_action_raises_clear_error(action, message):
    env = DartReacherEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_unknown_observation_is_a_clear_error():
    with pytest.raises(ValueError, match="observation='rgb'"):
        DartReacherEnv(observation="rgb")
