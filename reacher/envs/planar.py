"""The planar reacher: thesis 5.1.1, "Simulation with Matplotlib" (docs/design.md §2.1).

A two-segment arm in the square [-1, 1]² with its base at the origin. Each step turns the
shoulder and the elbow by at most 2° (action a ∈ [-1, 1]², clipped). The reward is the thesis'
r = r_dist · r_ctrl with r_dist = exp(-d) and r_ctrl = d_old - d_new, divided by the largest
possible one-step change of d so that it lies in [-1, 1]. An episode succeeds (``terminated``)
when the gripper is within 0.1 of the target and is ``truncated`` after 1000 steps.

Choices the thesis leaves open (docs/design.md, "Chosen"): segment lengths 0.45 and 0.45; angles reported
as θ/π in [-1, 1); start angles uniform in [-π, π); the target uniform over the reachable disk,
drawn again while it lies within the success distance of the start (an episode that is won
before the first action measures nothing).

The kinematics live in :mod:`reacher.envs.kinematics`, shared with the renderers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

if TYPE_CHECKING:
    import torch

# torch is imported only where a device is given: processes that step numpy arms (the workers of
# AsyncEnvironment and of the simulation server) then start without it.
from reacher.envs.kinematics import (
    IMAGE_SIZE, MAX_DISTANCE_CHANGE, REACH, STEP_ANGLE, SUCCESS_DISTANCE, gripper_distance, sample_starts,
    state_observation,
)
from reacher.envs.task import MAX_EPISODE_STEPS, array_module, check_action, check_options, reach_reward, wrap_angle

def _observation_space(observation: str) -> spaces.Space:
    state = spaces.Box(low=np.array([-1, -1, -REACH, -REACH], np.float32),
                       high=np.array([1, 1, REACH, REACH], np.float32), dtype=np.float32)
    pixels = spaces.Box(0, 255, shape=(IMAGE_SIZE, IMAGE_SIZE, 1), dtype=np.uint8)
    return {"state": state, "pixels": pixels, "both": spaces.Dict({"state": state, "pixels": pixels})}[observation]


def _make_renderer(kind: str, size: int, background_noise: bool, device: torch.device | None = None) -> Any:
    # imported when a frame is wanted: a states-only worker process starts without matplotlib
    from reacher.envs.planar_rendering import FastRenderer, MatplotlibRenderer

    if kind == "fast":
        return FastRenderer(size, background_noise, device)
    if kind == "matplotlib":
        if device is not None:
            raise ValueError(f"renderer='matplotlib' draws numpy frames only, not on device={device}; "
                             "use renderer='fast'")
        return MatplotlibRenderer(size, background_noise)
    raise ValueError(f"renderer={kind!r}; expected 'fast' or 'matplotlib'")


class PlanarReacherEnv(gym.Env):
    """The planar two-joint reacher as a Gymnasium environment (``reacher/PlanarReacher-v0``).

    :param observation: ``"state"`` (4 float32 physical states), ``"pixels"`` (64×64×1 uint8) or
        ``"both"`` (a Dict with keys ``"state"`` and ``"pixels"``)
    :param background_noise: draw the fixed pattern of white dots behind the arm
    :param render_mode: ``None`` or ``"rgb_array"`` (``render_size``² RGB frames)
    :param renderer: ``"fast"`` (the batched rasteriser) or ``"matplotlib"`` (the reference look)
    :param max_episode_steps: truncation limit
    :param render_size: side of the frames that ``render()`` returns
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, observation: str = "state", background_noise: bool = False, render_mode: str | None = None,
                 renderer: str = "fast", max_episode_steps: int = MAX_EPISODE_STEPS, render_size: int = 256) -> None:
        check_options(observation, max_episode_steps, render_mode)
        self.observation = observation
        self.background_noise = background_noise
        self.render_mode = render_mode
        self.max_episode_steps = max_episode_steps
        self.observation_space = _observation_space(observation)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._renderer = _make_renderer(renderer, IMAGE_SIZE, background_noise) if observation != "state" else None
        self._render_args = (renderer, render_size, background_noise)
        self._frame_renderer: Any = None
        self._angles = np.zeros(2)
        self._target = np.zeros(2)
        self._steps = 0

    @property
    def angles(self) -> np.ndarray:
        """Joint angles in radians (a copy)."""
        return self._angles.copy()

    @property
    def target(self) -> np.ndarray:
        """Target position (a copy)."""
        return self._target.copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        angles, target = sample_starts([self.np_random])
        self._angles, self._target = angles[0], target[0]
        self._steps = 0
        distance = gripper_distance(self._angles, self._target)
        return self._observe(), {"distance": float(distance), "is_success": False}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        action = np.asarray(action, dtype=np.float64)
        check_action(action, (2,))
        distance_before = gripper_distance(self._angles, self._target)
        self._angles = wrap_angle(self._angles + np.clip(action, -1.0, 1.0) * STEP_ANGLE)
        self._steps += 1
        distance = gripper_distance(self._angles, self._target)
        success = bool(distance < SUCCESS_DISTANCE)
        reward = float(reach_reward(distance_before, distance, MAX_DISTANCE_CHANGE))
        truncated = self._steps >= self.max_episode_steps and not success
        return self._observe(), reward, success, truncated, {"distance": float(distance), "is_success": success}

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        if self._frame_renderer is None:
            kind, size, noise = self._render_args
            self._frame_renderer = _make_renderer(kind, size, noise)
        frame = self._frame_renderer.render(self._angles[None], self._target[None])[0]
        return np.repeat(frame[:, :, None], 3, axis=2)

    def _observe(self) -> Any:
        state = state_observation(self._angles, self._target)
        if self.observation == "state":
            return state
        pixels = self._renderer.render(self._angles[None], self._target[None])[0][:, :, None]
        return pixels if self.observation == "pixels" else {"state": state, "pixels": pixels}


class PlanarReacherVecEnv(VectorEnv):
    """N planar reachers stepped at once (``gymnasium.make_vec("reacher/PlanarReacher-v0", N)``).

    Sub-environment ``i`` reset with ``seed`` behaves exactly like ``PlanarReacherEnv`` reset with
    ``seed + i`` (numpy backend, float64). With ``device`` set, the state lives in torch tensors
    on that device and observations, rewards and flags come back as tensors there.

    Finished sub-environments reset in the same step (``AutoresetMode.SAME_STEP``): the returned
    observation is the new episode's first; ``info["final_obs"]`` holds every sub-environment's
    observation before any reset, with ``info["_final_obs"]`` marking the ones that finished.

    :param num_envs: number of arms
    :param observation: as for ``PlanarReacherEnv``
    :param background_noise: as for ``PlanarReacherEnv``
    :param device: ``None`` for numpy arrays, else a torch device
    :param dtype: torch dtype (or its name) of the state on ``device``
    :param max_episode_steps: truncation limit
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int, observation: str = "state", background_noise: bool = False,
                 device: str | torch.device | None = None, dtype: str | torch.dtype = "float32",
                 max_episode_steps: int = MAX_EPISODE_STEPS, render_mode: str | None = None) -> None:
        check_options(observation, max_episode_steps, None)
        if not (isinstance(num_envs, int) and num_envs > 0):
            raise ValueError(f"num_envs={num_envs!r}; expected a positive int")
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r}: the batched reacher returns pixels as observations only")
        self.num_envs = num_envs
        self.observation = observation
        self.max_episode_steps = max_episode_steps
        if device is not None:
            import torch

            dtype = getattr(torch, dtype) if isinstance(dtype, str) else dtype
        self.device = None if device is None else torch.device(device)
        self.single_observation_space = _observation_space(observation)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._renderer = (_make_renderer("fast", IMAGE_SIZE, background_noise, self.device)
                          if observation != "state" else None)
        if self.device is None:
            self.xp, zeros = np, lambda *s: np.zeros(s)  # noqa: E731
        else:
            self.xp, zeros = (array_module(torch.zeros(1)),
                              lambda *s: torch.zeros(s, dtype=dtype, device=self.device))  # noqa: E731
        self._angles, self._target = zeros(num_envs, 2), zeros(num_envs, 2)
        self._distance = zeros(num_envs)
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._rngs = [seeding.np_random(None)[0] for _ in range(num_envs)]

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        """Reset all sub-environments, or those in ``options["reset_mask"]``."""
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"got {len(seeds)} seeds for {self.num_envs} environments")
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        mask = (np.ones(self.num_envs, bool) if not options or "reset_mask" not in options
                else np.asarray(options["reset_mask"], bool))
        self._reset_envs(np.flatnonzero(mask))
        return self._observe(), {"distance": self._distance, "_distance": np.ones(self.num_envs, bool)}

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict]:
        xp = self.xp
        if self.device is None:
            actions = np.asarray(actions, dtype=np.float64)
        else:
            import torch

            actions = torch.as_tensor(actions, dtype=self._angles.dtype, device=self.device)
        check_action(actions, (self.num_envs, 2))
        self._angles = wrap_angle(self._angles + xp.clip(actions, -1.0, 1.0) * STEP_ANGLE)
        self._steps += 1
        distance = gripper_distance(self._angles, self._target)
        reward = reach_reward(self._distance, distance, MAX_DISTANCE_CHANGE)
        self._distance = distance
        terminated = distance < SUCCESS_DISTANCE
        truncated = self._as_flags(self._steps >= self.max_episode_steps) & ~terminated
        observation = self._observe()
        info = {"distance": distance, "is_success": terminated}
        done = np.flatnonzero(self._to_numpy(terminated | truncated))
        if len(done):
            info["final_obs"] = observation
            info["_final_obs"] = terminated | truncated
            self._reset_envs(done)
            observation = self._patched(observation, done)
        return observation, reward, terminated, truncated, info

    def state_dict(self) -> dict[str, Any]:
        """The arms, their step counts and every sub-environment's random generator: what a
        checkpoint needs to go on exactly (as numpy arrays)."""
        return {"angles": self._to_numpy(self._angles).copy(), "target": self._to_numpy(self._target).copy(),
                "distance": self._to_numpy(self._distance).copy(), "steps": self._steps.copy(),
                "rngs": [rng.bit_generator.state for rng in self._rngs]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if len(state["rngs"]) != self.num_envs:
            raise ValueError(f"the state holds {len(state['rngs'])} arms; this batch has {self.num_envs}")
        for name in ("angles", "target", "distance"):
            value = state[name] if self.device is None else self._to_device(state[name], self._angles.dtype)
            getattr(self, f"_{name}")[...] = value
        self._steps[:] = state["steps"]
        self._rngs = [seeding.np_random(0)[0] for _ in range(self.num_envs)]
        for rng, saved in zip(self._rngs, state["rngs"]):
            rng.bit_generator.state = saved

    def _patched(self, observation: Any, indices: np.ndarray) -> Any:
        """A copy of ``observation`` with the rows ``indices`` observed anew (after their reset)."""
        index = indices if self.device is None else self._to_device(indices)
        fresh = self._observe(index)
        if not isinstance(observation, dict):
            observation, fresh = {"obs": observation}, {"obs": fresh}
        patched = {}
        for key, value in observation.items():
            value = value.copy() if self.device is None else value.clone()
            value[index] = fresh[key]
            patched[key] = value
        return patched.get("obs", patched)

    def _reset_envs(self, indices: np.ndarray) -> None:
        if not len(indices):
            return
        angles, target = sample_starts([self._rngs[i] for i in indices])
        if self.device is not None:
            index = self._to_device(indices)
            angles, target = self._to_device(angles, self._angles.dtype), self._to_device(target, self._angles.dtype)
        else:
            index = indices
        self._angles[index] = angles
        self._target[index] = target
        self._distance[index] = gripper_distance(angles, target)
        self._steps[indices] = 0

    def _to_device(self, array: np.ndarray, dtype: Any = None) -> Any:
        import torch

        return torch.as_tensor(array, dtype=dtype, device=self.device)

    def _as_flags(self, flags: np.ndarray) -> Any:
        return flags if self.device is None else self._to_device(flags)

    def _to_numpy(self, array: Any) -> np.ndarray:
        return array if self.device is None else array.cpu().numpy()

    def _observe(self, index: Any = slice(None)) -> Any:
        angles, target = self._angles[index], self._target[index]
        state = state_observation(angles, target)
        if self.observation == "state":
            return state
        pixels = self._renderer.render(angles, target)[..., None]
        return pixels if self.observation == "pixels" else {"state": state, "pixels": pixels}
