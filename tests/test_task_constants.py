"""The task's numbers, pinned as numbers (docs/design.md §2.1, §2.2), and measured on the running
environments where they act: a test that compared a module's constant with itself would follow it
when it changes; these fail.

Planar (thesis 5.1.1): links 0.45 and 0.45, 2° per step and unit of action, success within 0.1,
truncation after 1000 steps, the reward r = exp(-d)·(d_old − d_new) divided by the largest
one-step change of d, (l1 + 2·l2)·2°. Dart (thesis 5.1.2, dart-env's reacher2d): damping 8.0 and
3.0, time step 0.01 with frame skip 2, torque 200·a, fingertip 0.21 from the shoulder, the target in
the disk of radius 0.2, success within 0.025.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from reacher.envs import kinematics
from reacher.envs.dart import DartReacherEnv
from reacher.envs.planar import PlanarReacherEnv
from reacher.registry import make_env

DEGREES_2 = 2 * math.pi / 180
NORMALISER = (0.45 + 2 * 0.45) * DEGREES_2  # 0.0471238898…


def gripper(angles):
    """Forward kinematics written here, not imported: links 0.45 and 0.45."""
    shoulder, total = angles[0], angles[0] + angles[1]
    return np.array([0.45 * math.cos(shoulder) + 0.45 * math.cos(total),
                     0.45 * math.sin(shoulder) + 0.45 * math.sin(total)])


def planar(angles, target) -> PlanarReacherEnv:
    env = PlanarReacherEnv()
    env.reset(seed=0)
    env._angles, env._target = np.asarray(angles, float), np.asarray(target, float)
    return env


def test_planar_constants_are_the_thesis_numbers():
    assert kinematics.LINK_LENGTHS == (0.45, 0.45)
    assert kinematics.STEP_ANGLE == pytest.approx(0.034906585, abs=1e-9)
    assert kinematics.SUCCESS_DISTANCE == 0.1
    assert kinematics.MAX_DISTANCE_CHANGE == pytest.approx(0.0471238898, abs=1e-9)
    assert kinematics.REACH == pytest.approx(0.9)


def test_a_full_action_turns_each_joint_by_2_degrees_and_the_reward_is_normalised_by_1_35_times_2_degrees():
    angles, target = np.array([0.3, -0.7]), np.array([-0.5, 0.2])
    env = planar(angles, target)
    observation, reward, terminated, truncated, _ = env.step(np.array([1.0, -1.0]))
    after = angles + np.array([DEGREES_2, -DEGREES_2])
    assert observation[:2] * math.pi == pytest.approx(after, abs=1e-6)  # observed as θ/π
    before_d, after_d = np.linalg.norm(gripper(angles) - target), np.linalg.norm(gripper(after) - target)
    assert reward == pytest.approx(math.exp(-after_d) * (before_d - after_d) / NORMALISER, rel=1e-9)
    assert not terminated and not truncated
    # an action beyond the bounds turns by no more than 2°
    env = planar(angles, target)
    observation, *_ = env.step(np.array([5.0, 0.0]))
    assert observation[0] * math.pi == pytest.approx(angles[0] + DEGREES_2, abs=1e-6)


@pytest.mark.parametrize("distance, succeeds", [(0.0995, True), (0.1005, False)])
def test_success_is_the_gripper_within_0_1_of_the_target(distance, succeeds):
    angles = np.array([0.4, 1.1])
    direction = np.array([math.cos(0.9), math.sin(0.9)])
    env = planar(angles, gripper(angles) + distance * direction)
    _, _, terminated, _, _ = env.step(np.zeros(2))
    assert terminated is succeeds


def test_an_episode_is_truncated_after_1000_steps():
    env = make_env("reacher/PlanarReacher-v0")
    env.reset(seed=3)
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.zeros(2))  # standing still never reaches
        assert not terminated
        steps += 1
    assert steps == 1000


def test_dart_dynamics_are_dart_envs_reacher2d():
    env = DartReacherEnv()
    env.reset(seed=0)
    world, arm = env.model.world, env.model.arm
    assert world.getTimeStep() == 0.01
    assert [arm.getJoint(i).getDampingCoefficient(0) for i in range(2)] == [8.0, 3.0]
    assert np.linalg.norm(world.getGravity()) == 0.0
    # the fingertip 0.21 from the shoulder, stretched out along x
    env.set_state((0.0, 0.0))
    assert np.linalg.norm(env.fingertip[:2]) == pytest.approx(0.21, abs=1e-6)
    # one step is two time steps of 0.01; a full shoulder torque from rest turns the shoulder forward
    env.set_state((0.0, 0.0))
    time_before = world.getTime()
    env.step(np.array([1.0, 0.0]))
    assert world.getTime() - time_before == pytest.approx(0.02)
    assert env.velocities[0] > 0


def test_dart_targets_lie_in_the_disk_of_0_2_and_success_is_within_0_025():
    env = DartReacherEnv()
    radii = []
    for seed in range(200):
        env.reset(seed=seed)
        radii.append(np.linalg.norm(env.target[:2]))
    assert max(radii) <= 0.2 and max(radii) > 0.18  # uniform over the disk: some near its edge
    env.reset(seed=0)
    for distance, succeeds in ((0.0245, True), (0.0255, False)):
        env.set_state(env.angles, target=env.fingertip[:2] + np.array([distance, 0.0]))
        # a zero action from rest: the arm does not move, so success is the distance alone
        _, _, terminated, _, _ = env.step(np.zeros(2))
        assert terminated is succeeds, distance
