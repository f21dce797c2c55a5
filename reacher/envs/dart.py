"""The Dart reacher: thesis 5.1.2, "More Realistic Simulation with Dart" (docs/design.md §2.2).

The physics is DART's, through dartpy, replicating DartEnv/dart-env's ``reacher2d`` task (itself
a copy of Gym's MuJoCo Reacher): two capsule links of 0.1 m (radius 0.01) with the fingertip at
0.21 m from the base, revolute joints about the vertical axis with damping 8.0 and 3.0, no
gravity, time step 0.01 with frame skip 2, torque 200·a for a ∈ [-1, 1]², the target uniform in
the disk of radius 0.2, the start angles and velocities within ±0.01 and ±0.005 of zero.

Masses and centres of mass are those of ``reacher2d.skel``. That file gives no moments of
inertia, so DART leaves each body at its default, the identity; we do the same. (Inertia from
the capsules' shapes would be ~10⁴ times smaller and turn the arm into a velocity-controlled
one that jumps up to 1.3 rad per step; the identity is also what MuJoCo's ``armature="1"`` gives
the Gym reacher.)

Like the thesis, the 11 observations of dart-env are reduced to the 4 of the planar reacher: the
two joint angles (θ/π, wrapped into [-1, 1)) and the target position (x, y) in metres. The
success distance is 0.025 (0.1 scaled by the reach ratio, docs/design.md, "Chosen"), the reward the planar
one, normalised by the largest change of distance that one step can make (2 × 0.21: the
fingertip stays on its disk), the episode is truncated after 1000 steps. As in the planar
reacher, a target that starts within the success distance is drawn again.

Pixels are drawn from DART's own shape nodes by :class:`reacher.envs.dart_rendering.DartRenderer`,
headless: colour, 64×64, the target enlarged, cropped to the region of arm and target.
"""

from __future__ import annotations

import math
from typing import Any

import dartpy as dart
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from reacher.envs.task import MAX_EPISODE_STEPS, check_action, check_options, point_in_disk, reach_reward

LINK_LENGTH: float = 0.1
LINK_RADIUS: float = 0.01
FINGERTIP_OFFSET: float = 0.11
"""Fingertip position along the second link, from the elbow (so 0.21 from the base)."""
REACH: float = LINK_LENGTH + FINGERTIP_OFFSET
LINK_MASS: float = 0.03455752
FINGERTIP_MASS: float = 0.00418879
FINGERTIP_DIAMETER: float = 0.02
TARGET_DIAMETER: float = 0.009
BASE_SIZE: tuple[float, float, float] = (0.022, 0.022, 0.02)
GROUND_SIZE: tuple[float, float, float] = (1.0, 1.0, 0.05)
ARM_HEIGHT: float = 0.01
"""Height of the arm's plane (and the target) above the ground."""
DAMPING: tuple[float, float] = (8.0, 3.0)
TIME_STEP: float = 0.01
FRAME_SKIP: int = 2
TORQUE_SCALE: float = 200.0
TARGET_RADIUS: float = 0.2
START_ANGLE_NOISE: float = 0.01
START_VELOCITY_NOISE: float = 0.005
SUCCESS_DISTANCE: float = 0.025
MAX_DISTANCE_CHANGE: float = 2 * REACH
IMAGE_SIZE: int = 64
# colours of reacher2d.skel
LINK_COLOR = (0.0, 0.4, 0.6)
FINGERTIP_COLOR = (1.0, 0.8, 0.6)
TARGET_COLOR = (0.9, 0.2, 0.2)
GROUND_COLOR = (0.9, 0.9, 0.9)
BASE_COLOR = (0.9, 0.4, 0.6)


def _translation(x: float, y: float, z: float) -> dart.math.Isometry3:
    transform = dart.math.Isometry3()
    transform.set_translation([x, y, z])
    return transform


def _add_shape(body: dart.dynamics.BodyNode, shape: dart.dynamics.Shape, color: tuple,
               transform: dart.math.Isometry3) -> None:
    node = body.createShapeNode(shape)
    node.setRelativeTransform(transform)
    node.createVisualAspect().setColor(list(color))


class DartReacherWorld:
    """The DART world of the reacher: a static ground, the two-link arm and the target.

    Attributes: ``world``, ``arm`` (the skeleton with the two revolute joints), ``fingertip``
    (its last body node) and ``target`` (a skeleton of its own with a free joint).
    """

    def __init__(self) -> None:
        dynamics = dart.dynamics
        self.world = dart.simulation.World()
        self.world.setGravity([0.0, 0.0, 0.0])
        self.world.setTimeStep(TIME_STEP)

        ground = dynamics.Skeleton("ground")
        _, floor = ground.createWeldJointAndBodyNodePair(None)
        _add_shape(floor, dynamics.BoxShape(list(GROUND_SIZE)), GROUND_COLOR, _translation(0, 0, -GROUND_SIZE[2] / 2))
        _add_shape(floor, dynamics.BoxShape(list(BASE_SIZE)), BASE_COLOR, _translation(0, 0, 0))

        self.arm = dynamics.Skeleton("arm")
        parent = None
        for index, offset in enumerate((0.0, LINK_LENGTH)):
            properties = dynamics.RevoluteJointProperties()
            properties.mName = f"joint{index}"
            properties.mAxis = [0.0, 0.0, 1.0]
            properties.mT_ParentBodyToJoint = _translation(offset, 0.0, ARM_HEIGHT if parent is None else 0.0)
            joint, link = self.arm.createRevoluteJointAndBodyNodePair(parent, properties)
            joint.setDampingCoefficient(0, DAMPING[index])
            link.setName(f"link{index}")
            # the capsule's axis is its local z: turn it onto the link's x axis
            along_link = _translation(LINK_LENGTH / 2, 0.0, 0.0)
            along_link.set_rotation(dart.math.eulerXYZToMatrix([0.0, math.pi / 2, 0.0]))
            _add_shape(link, dynamics.CapsuleShape(LINK_RADIUS, LINK_LENGTH), LINK_COLOR, along_link)
            link.setInertia(dynamics.Inertia(LINK_MASS, [LINK_LENGTH / 2, 0.0, 0.0], np.eye(3)))
            parent = link
        weld, self.fingertip = self.arm.createWeldJointAndBodyNodePair(parent)
        weld.setTransformFromParentBodyNode(_translation(FINGERTIP_OFFSET, 0.0, 0.0))
        self.fingertip.setName("fingertip")
        self.fingertip.setInertia(dynamics.Inertia(FINGERTIP_MASS, [0.0, 0.0, 0.0], np.eye(3)))
        _add_shape(self.fingertip, dynamics.EllipsoidShape([FINGERTIP_DIAMETER] * 3), FINGERTIP_COLOR,
                   _translation(0, 0, 0))

        self.target = dynamics.Skeleton("target")
        _, target_body = self.target.createFreeJointAndBodyNodePair(None)
        target_body.setName("target")
        _add_shape(target_body, dynamics.EllipsoidShape([TARGET_DIAMETER] * 3), TARGET_COLOR, _translation(0, 0, 0))
        self.target.setMobile(False)

        for skeleton in (ground, self.arm, self.target):
            self.world.addSkeleton(skeleton)

    def fingertip_position(self) -> np.ndarray:
        """(x, y) of the fingertip in the arm's plane."""
        return np.asarray(self.fingertip.getWorldTransform().translation())[:2].copy()

    def target_position(self) -> np.ndarray:
        """(x, y) of the target."""
        return np.asarray(self.target.getPositions())[3:5].copy()

    def set_target(self, xy: np.ndarray) -> None:
        self.target.setPositions([0.0, 0.0, 0.0, float(xy[0]), float(xy[1]), ARM_HEIGHT])

    def step(self, torques: np.ndarray, frames: int = FRAME_SKIP) -> None:
        """Apply ``torques`` (N·m) for ``frames`` physics steps; DART clears forces after each."""
        for _ in range(frames):
            self.arm.setForces(torques)
            self.world.step()


class DartReacherEnv(gym.Env):
    """The Dart reacher as a Gymnasium environment (``reacher/DartReacher-v0``).

    The interface is that of :class:`reacher.envs.planar.PlanarReacherEnv`; pixels are colour,
    ``(64, 64, 3)`` uint8.

    :param observation: ``"state"``, ``"pixels"`` or ``"both"``
    :param render_mode: ``None`` or ``"rgb_array"`` (``render_size``² frames of the same view)
    :param max_episode_steps: truncation limit
    :param render_size: side of the frames that ``render()`` returns

    ``pixel_renderer`` (a :class:`DartRenderer`, with pixel observations) draws the 64×64 view.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": int(round(1 / (TIME_STEP * FRAME_SKIP)))}

    def __init__(self, observation: str = "state", render_mode: str | None = None,
                 max_episode_steps: int = MAX_EPISODE_STEPS, render_size: int = 256) -> None:
        from reacher.envs.dart_rendering import DartRenderer

        check_options(observation, max_episode_steps, render_mode)
        self.observation = observation
        self.render_mode = render_mode
        self.max_episode_steps = max_episode_steps
        self.model = DartReacherWorld()
        state = spaces.Box(low=np.array([-1, -1, -TARGET_RADIUS, -TARGET_RADIUS], np.float32),
                           high=np.array([1, 1, TARGET_RADIUS, TARGET_RADIUS], np.float32), dtype=np.float32)
        pixels = spaces.Box(0, 255, shape=(IMAGE_SIZE, IMAGE_SIZE, 3), dtype=np.uint8)
        self.observation_space = {"state": state, "pixels": pixels,
                                  "both": spaces.Dict({"state": state, "pixels": pixels})}[observation]
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.pixel_renderer = DartRenderer(self.model.world, IMAGE_SIZE) if observation != "state" else None
        self._frame_renderer = DartRenderer(self.model.world, render_size) if render_mode else None
        self._steps = 0

    @property
    def angles(self) -> np.ndarray:
        """Joint angles in radians, as DART integrates them (not wrapped)."""
        return np.asarray(self.model.arm.getPositions()).copy()

    @property
    def velocities(self) -> np.ndarray:
        """Joint velocities in rad/s."""
        return np.asarray(self.model.arm.getVelocities()).copy()

    @property
    def target(self) -> np.ndarray:
        return self.model.target_position()

    @property
    def fingertip(self) -> np.ndarray:
        return self.model.fingertip_position()

    def set_state(self, angles: Any, velocities: Any = (0.0, 0.0), target: Any = None) -> None:
        """Put the arm (and the target) where a test or a figure wants it."""
        self.model.arm.setPositions(np.asarray(angles, dtype=np.float64))
        self.model.arm.setVelocities(np.asarray(velocities, dtype=np.float64))
        if target is not None:
            self.model.set_target(np.asarray(target, dtype=np.float64))

    def distance(self) -> float:
        """Distance between fingertip and target."""
        return float(np.linalg.norm(self.fingertip - self.target))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        rng = self.np_random
        self.model.world.reset()
        self.model.arm.setPositions(rng.uniform(-START_ANGLE_NOISE, START_ANGLE_NOISE, size=2))
        self.model.arm.setVelocities(rng.uniform(-START_VELOCITY_NOISE, START_VELOCITY_NOISE, size=2))
        while True:
            self.model.set_target(np.array(point_in_disk(rng, TARGET_RADIUS)))
            if self.distance() >= SUCCESS_DISTANCE:
                break
        self._steps = 0
        return self._observe(), {"distance": self.distance(), "is_success": False}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        action = np.asarray(action, dtype=np.float64)
        check_action(action, (2,))
        distance_before = self.distance()
        self.model.step(np.clip(action, -1.0, 1.0) * TORQUE_SCALE)
        self._steps += 1
        distance = self.distance()
        success = distance < SUCCESS_DISTANCE
        reward = float(reach_reward(distance_before, distance, MAX_DISTANCE_CHANGE))
        truncated = self._steps >= self.max_episode_steps and not success
        return self._observe(), reward, success, truncated, {"distance": distance, "is_success": success}

    def render(self) -> np.ndarray | None:
        if self._frame_renderer is None:
            return None
        return self._frame_renderer.render()

    def _observe(self) -> Any:
        # DART's angles turn freely (many turns), beyond what task.wrap_angle is for
        angles = (np.remainder(np.asarray(self.model.arm.getPositions()) + math.pi, 2 * math.pi) - math.pi) / math.pi
        state = np.concatenate([angles, self.target]).astype(np.float32)
        if self.observation == "state":
            return state
        pixels = self.pixel_renderer.render()
        return pixels if self.observation == "pixels" else {"state": state, "pixels": pixels}
