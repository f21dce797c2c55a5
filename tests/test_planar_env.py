"""The planar reacher against the numbers of docs/design.md §2.1."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from reacher.envs.kinematics import (
    LINK_LENGTHS, MAX_DISTANCE_CHANGE, STEP_ANGLE, SUCCESS_DISTANCE, forward_kinematics, gripper_distance,
)
from reacher.envs.planar import PlanarReacherEnv, PlanarReacherVecEnv

ENV_ID = "reacher/PlanarReacher-v0"


def set_state(env: PlanarReacherEnv, angles, target) -> None:
    env._angles, env._target = np.asarray(angles, float), np.asarray(target, float)


@pytest.mark.parametrize("angles, expected", [
    ((0.0, 0.0), (0.9, 0.0)),
    ((math.pi / 2, 0.0), (0.0, 0.9)),
    ((0.0, math.pi / 2), (0.45, 0.45)),
    ((math.pi, -math.pi / 2), (-0.45, 0.45)),
    ((-math.pi / 2, math.pi), (0.0, 0.0)),
])
def test_gripper_position_at_known_angles(angles, expected):
    _, gripper = forward_kinematics(np.array(angles))
    np.testing.assert_allclose(gripper, expected, atol=1e-12)


def test_action_turns_joints_by_two_degrees_and_is_clipped():
    env = PlanarReacherEnv()
    env.reset(seed=0)
    set_state(env, (0.0, 0.0), (-0.5, -0.5))
    env.step(np.array([1.0, -1.0]))
    np.testing.assert_allclose(env.angles, [STEP_ANGLE, -STEP_ANGLE])
    env.step(np.array([5.0, -0.5]))  # 5 is clipped to 1
    np.testing.assert_allclose(env.angles, [2 * STEP_ANGLE, -1.5 * STEP_ANGLE])
    observation, *_ = env.step(np.zeros(2))
    np.testing.assert_allclose(observation[:2], [2 * STEP_ANGLE / math.pi, -1.5 * STEP_ANGLE / math.pi], rtol=1e-6)


def test_reward_sign_and_bounds_over_random_transitions():
    env = PlanarReacherEnv()
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    rewards, changes = [], []
    for _ in range(5000):
        before = gripper_distance(env.angles, env.target)
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
        rewards.append(reward)
        changes.append(before - info["distance"])
        np.testing.assert_allclose(reward,
                                   math.exp(-info["distance"]) * (before - info["distance"]) / MAX_DISTANCE_CHANGE)
        if terminated or truncated:
            env.reset()
    rewards, changes = np.array(rewards), np.array(changes)
    assert np.all(np.abs(rewards) <= 1.0)
    assert np.all(np.sign(rewards) == np.sign(changes))  # closer is positive, farther negative
    assert rewards.max() > 0.3 and rewards.min() < -0.3  # the normalisation uses the range


def test_largest_step_change_stays_within_normalisation():
    # stretched arm, both joints turning the same way: the fastest the gripper can move
    env = PlanarReacherEnv()
    env.reset(seed=0)
    set_state(env, (0.0, 0.0), (-0.9, 0.0))
    _, reward, *_ = env.step(np.array([1.0, 1.0]))
    assert 0 < abs(reward) <= 1.0


@pytest.mark.parametrize("toward, expected_reward", [(True, 0.635672972441452), (False, -0.578508940284669)])
def test_reward_when_the_gripper_moves_along_the_line_to_the_target(toward, expected_reward):
    """Target on the gripper's line of motion: the reward is the formula's value for the largest
    one-step move, so a normaliser other than (l1 + 2·l2)·rad(2°) fails by far.

    Stretched arm (0, 0), gripper at (0.9, 0); action (1, 1) turns the shoulder by 2° and the
    elbow by 2°, so the gripper goes to 0.45·(cos 2° + cos 4°, sin 2° + sin 4°), a chord of
    |Δ| = 0.0471151180 (0.99981 of the bound 1.35·rad(2°) = 0.0471238898). With the target 0.5
    ahead on that line d goes 0.5 → 0.5 − |Δ|: r = exp(−0.452885)·|Δ|/0.0471239 = 0.6356730;
    0.5 behind, d goes 0.5 → 0.5 + |Δ|: r = −exp(−0.547115)·|Δ|/0.0471239 = −0.5785089.
    (A normaliser of (l1 + l2)·rad(2°) would give 0.9535, one of 2·reach 0.0166.)
    """
    step = math.radians(2.0)
    start = np.array([0.9, 0.0])
    chord = 0.45 * np.array([math.cos(step) + math.cos(2 * step) - 2.0, math.sin(step) + math.sin(2 * step)])
    length = float(np.linalg.norm(chord))
    distance_before = 0.5
    distance_after = distance_before - length if toward else distance_before + length
    by_hand = math.exp(-distance_after) * (distance_before - distance_after) / (1.35 * step)
    assert by_hand == pytest.approx(expected_reward, rel=1e-12)  # the docstring's arithmetic
    env = PlanarReacherEnv()
    env.reset(seed=0)
    set_state(env, (0.0, 0.0), start + (1 if toward else -1) * distance_before * chord / length)
    _, reward, terminated, truncated, info = env.step(np.array([1.0, 1.0]))
    assert info["distance"] == pytest.approx(distance_after, abs=1e-12)
    assert reward == pytest.approx(expected_reward, rel=1e-9)
    assert not terminated and not truncated


def test_success_below_point_one_terminates():
    env = PlanarReacherEnv()
    env.reset(seed=0)
    _, gripper = forward_kinematics(np.array([STEP_ANGLE, 0.0]))
    # after one step of (1, 0) the gripper lies just inside the success distance of this target
    direction = np.array([0.0, 1.0])
    set_state(env, (0.0, 0.0), gripper + direction * (SUCCESS_DISTANCE - 1e-3))
    _, _, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
    assert terminated and not truncated and info["is_success"] and info["distance"] < SUCCESS_DISTANCE
    set_state(env, (0.0, 0.0), gripper + direction * (SUCCESS_DISTANCE + 1e-3))
    _, _, terminated, _, info = env.step(np.array([1.0, 0.0]))
    assert not terminated and not info["is_success"]


def test_truncation_after_1000_steps():
    env = PlanarReacherEnv()
    env.reset(seed=3)
    set_state(env, (0.0, 0.0), (-0.6, 0.0))  # standing still never reaches it
    for step in range(1, 1001):
        _, _, terminated, truncated, _ = env.step(np.zeros(2))
        assert not terminated
        assert truncated == (step == 1000)


def test_reset_never_starts_inside_the_success_distance():
    env = PlanarReacherEnv()
    for seed in range(500):
        _, info = env.reset(seed=seed)
        assert info["distance"] >= SUCCESS_DISTANCE
        assert np.hypot(*env.target) <= sum(LINK_LENGTHS)


def test_same_seed_same_episode():
    def rollout(seed):
        env = gym.make(ENV_ID, observation="both")
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        states = [obs["state"]]
        for _ in range(50):
            obs, *_ = env.step(env.action_space.sample())
            states.append(obs["state"])
        return np.array(states), obs["pixels"]

    (a, pa), (b, pb), (c, _) = rollout(7), rollout(7), rollout(8)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(pa, pb)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("action, message", [
    (np.zeros(3), "shape"), (np.zeros((1, 2)), "shape"), (np.array([np.nan, 0.0]), "NaN"),
    (np.array([0.0, np.inf]), "infinite"),
])
def test_malformed_action_raises_clear_error(action, message):
    env = PlanarReacherEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


@pytest.mark.parametrize("kwargs, message", [
    ({"observation": "rgb"}, "observation='rgb'"),
    ({"renderer": "opengl", "observation": "pixels"}, "renderer='opengl'"),
    ({"max_episode_steps": 0}, "max_episode_steps=0"), ({"render_mode": "human"}, "render_mode='human'"),
])
def test_bad_constructor_arguments_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PlanarReacherEnv(**kwargs)


@pytest.mark.parametrize("observation", ["state", "pixels", "both"])
def test_check_env_passes(observation):
    env = gym.make(ENV_ID, observation=observation, background_noise=True, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    frame = env.render()
    assert frame.shape == (256, 256, 3) and frame.dtype == np.uint8 and frame.max() == 255


def test_spaces_match_spec():
    env = gym.make(ENV_ID, observation="both")
    assert env.observation_space["state"].shape == (4,) and env.observation_space["state"].dtype == np.float32
    assert env.observation_space["pixels"].shape == (64, 64, 1) and env.observation_space["pixels"].dtype == np.uint8
    assert env.action_space.shape == (2,) and np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)


def run_single_envs(n, seed, actions, observation):
    envs = [PlanarReacherEnv(observation=observation) for _ in range(n)]
    obs = [e.reset(seed=seed + i)[0] for i, e in enumerate(envs)]
    records = []
    for step_actions in actions:
        step = []
        for env, action in zip(envs, step_actions):
            o, r, te, tr, _ = env.step(action)
            if te or tr:
                o, _ = env.reset()
            step.append((o, r, te, tr))
        records.append(step)
    return obs, records


@pytest.mark.parametrize("observation", ["state", "both"])
def test_batched_equals_single_environments(observation):
    n, seed, steps = 6, 11, 1500  # long enough for every arm to finish at least one episode
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.3, 1.3, size=(steps, n, 2))
    actions[:, :3] = [0.9, 0.6]  # spinning arms succeed often: exercises the autoreset
    first, records = run_single_envs(n, seed, actions, observation)
    vec = gym.make_vec(ENV_ID, num_envs=n, observation=observation)
    obs, _ = vec.reset(seed=seed)
    key = (lambda o: o["state"]) if observation == "both" else (lambda o: o)
    np.testing.assert_array_equal(key(obs), np.stack([key(o) for o in first]))
    episodes_done = 0
    for step_actions, step in zip(actions, records):
        obs, reward, terminated, truncated, _ = vec.step(step_actions)
        np.testing.assert_array_equal(key(obs), np.stack([key(s[0]) for s in step]))
        np.testing.assert_array_equal(reward, [s[1] for s in step])
        np.testing.assert_array_equal(terminated, [s[2] for s in step])
        np.testing.assert_array_equal(truncated, [s[3] for s in step])
        if observation == "both":
            np.testing.assert_array_equal(obs["pixels"], np.stack([s[0]["pixels"] for s in step]))
        episodes_done += int(np.sum(terminated | truncated))
    assert episodes_done >= n


def test_batched_final_observation_is_the_pre_reset_one():
    vec = PlanarReacherVecEnv(4)
    vec.reset(seed=0)
    for _ in range(1000):
        obs, _, terminated, truncated, info = vec.step(np.tile([1.0, 0.37], (4, 1)))
        if (terminated | truncated).any():
            break
    done = terminated | truncated
    np.testing.assert_array_equal(info["_final_obs"], done)
    final_distance = np.hypot(*(forward_kinematics(info["final_obs"][:, :2] * math.pi)[1] - info["final_obs"][:, 2:]).T)
    assert np.all(final_distance[terminated] < SUCCESS_DISTANCE + 1e-6)
    assert not np.array_equal(obs[done], info["final_obs"][done])


def test_batched_torch_matches_numpy():
    n = 64
    actions = np.random.default_rng(2).uniform(-1, 1, size=(200, n, 2))
    a = PlanarReacherVecEnv(n, observation="both")
    b = PlanarReacherVecEnv(n, observation="both", device="cpu", dtype="float64")
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    for step_actions in actions:
        oa, ra, ta, _, _ = a.step(step_actions)
        ob, rb, tb, _, _ = b.step(torch.as_tensor(step_actions))
        assert isinstance(ob["state"], torch.Tensor) and isinstance(rb, torch.Tensor)
        np.testing.assert_allclose(ob["state"].numpy(), oa["state"], atol=1e-6)
        np.testing.assert_allclose(rb.numpy(), ra, atol=1e-9)
        np.testing.assert_array_equal(tb.numpy(), ta)
        assert np.mean(ob["pixels"].numpy() != oa["pixels"]) < 1e-3


def test_batched_rejects_wrong_action_shape_and_nan():
    vec = PlanarReacherVecEnv(3)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\), expected \(3, 2\)"):
        vec.step(np.zeros(2))
    bad = np.zeros((3, 2))
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        vec.step(bad)
