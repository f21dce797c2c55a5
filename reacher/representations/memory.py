"""The random-action memory that the learned representations of thesis 6.2 and 6.3 learn from.

Episodes of uniformly random actions from random starts on the planar reacher (its batched
environment and fast renderer; grey frames, with or without the background pattern) or on the
Dart reacher (``env="dart"``: colour frames, one environment stepped after the other); for each
step the uint8 frame, the physical state, the action and the next physical state. When the arm
happens to reach the target within an episode's steps, the environment starts a new one in the
same slot (a new start and target), so every episode slot holds exactly ``steps`` transitions;
:meth:`RandomActionMemory.pair_indices` finds the transitions whose next frame follows them.

The memory is written once to ``results/<profile>/memories/<name>/`` as ``.npy`` files and read
back memory-mapped, by index, so that a training never needs it all in RAM (the thesis' 1000
episodes are 4 GiB of frames). It is a cache, regenerated from its seed, never committed. A
generation writes into a ``.partial-*`` folder and renames it when every file is whole, so an
interrupted one leaves nothing that a later run could read as a memory.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from reacher.envs.kinematics import IMAGE_SIZE

from reacher.envs.planar import PlanarReacherVecEnv

ENVIRONMENTS = ("planar", "dart")

FILES = ("frames", "states", "actions", "next_states")
FORMAT_VERSION = 1


@dataclass(frozen=True)
class MemorySpec:
    """What a random-action memory holds; equal specs describe the same memory."""

    episodes: int
    """Episode slots of ``steps`` random actions to train on (the thesis: 1000)."""
    steps: int = 1000
    background_noise: bool = False
    seed: int = 0
    heldout_episodes: int = 1
    """Episodes more, after those, kept out of training for the held-out errors (the thesis had none)."""
    env: str = "planar"
    """``"planar"`` (grey 64×64 frames) or ``"dart"`` (colour 64×64×3 frames; no background pattern)."""

    def __post_init__(self) -> None:
        if self.env not in ENVIRONMENTS:
            raise ValueError(f"memory env={self.env!r}; expected one of {ENVIRONMENTS}")
        if self.env == "dart" and self.background_noise:
            raise ValueError("the Dart reacher has no background pattern: background_noise=True is for env='planar'")
        for name in ("episodes", "steps", "heldout_episodes"):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value > 0):
                raise ValueError(f"memory {name}={value!r}; expected a positive int")

    @property
    def total_episodes(self) -> int:
        return self.episodes + self.heldout_episodes

    @property
    def name(self) -> str:
        background = "background" if self.background_noise else "clean"
        prefix = "random" if self.env == "planar" else f"random-{self.env}"
        return f"{prefix}-{background}-e{self.episodes}-s{self.steps}-h{self.heldout_episodes}-seed{self.seed}"

    @property
    def channels(self) -> int:
        return 3 if self.env == "dart" else 1


class RandomActionMemory:
    """A memory on disk, memory-mapped: ``frames`` (N, 64, 64) uint8 (planar; (N, 64, 64, 3) Dart), ``states`` and
    ``next_states`` (N, 4) float32 (as the environment observes them), ``actions`` (N, 2) float32.
    Transition ``i`` belongs to episode ``i // steps``; ``train_indices`` and ``heldout_indices``
    split them by episode."""

    def __init__(self, folder: Path) -> None:
        folder = Path(folder)
        meta_path = folder / "meta.json"
        if not meta_path.exists():
            raise FileNotFoundError(f"{folder} holds no random-action memory (no meta.json); "
                                    f"build it with RandomActionMemory.build")
        self.folder = folder
        self.meta = json.loads(meta_path.read_text())
        self.spec = MemorySpec(**self.meta["spec"])
        self.channels = self.spec.channels
        arrays = {name: np.load(folder / f"{name}.npy", mmap_mode="r") for name in FILES}
        self.frames, self.states = arrays["frames"], arrays["states"]
        self.actions, self.next_states = arrays["actions"], arrays["next_states"]
        self.mean_frame = np.load(folder / "mean_frame.npy")
        expected = self.spec.total_episodes * self.spec.steps
        if len(self.frames) != expected:
            raise ValueError(f"memory {folder} holds {len(self.frames)} frames; its spec says {expected}")

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def train_size(self) -> int:
        return self.spec.episodes * self.spec.steps

    @property
    def train_indices(self) -> np.ndarray:
        return np.arange(self.train_size)

    @property
    def heldout_indices(self) -> np.ndarray:
        return np.arange(self.train_size, len(self))

    def pair_indices(self, indices: np.ndarray) -> np.ndarray:
        """Those of ``indices`` whose next frame (``i + 1``) shows the arm after their action: not
        the last step of an episode slot, nor a step after which the slot started a new episode."""
        indices = np.asarray(indices)
        indices = indices[(indices % self.spec.steps) != self.spec.steps - 1]
        follows = np.all(np.asarray(self.next_states[indices]) == np.asarray(self.states[indices + 1]), axis=1)
        return indices[follows]

    def batch(self, indices: np.ndarray, next_frames: bool = False) -> dict[str, np.ndarray]:
        """The transitions ``indices`` read from disk (sorted reads are the fast ones); with
        ``next_frames`` the frame after each too (for :meth:`pair_indices` only)."""
        indices = np.sort(np.asarray(indices))
        batch = {"frames": np.asarray(self.frames[indices]), "states": np.asarray(self.states[indices]),
                 "actions": np.asarray(self.actions[indices]), "next_states": np.asarray(self.next_states[indices])}
        if next_frames:
            batch["next_frames"] = np.asarray(self.frames[indices + 1])
        return batch

    @classmethod
    def load_or_build(cls, spec: MemorySpec, root: Path, progress: bool = True) -> RandomActionMemory:
        """The memory ``spec`` under ``root``, generated first where it is not there yet."""
        folder = Path(root) / spec.name
        if not (folder / "meta.json").exists():
            cls.build(spec, folder, progress=progress)
        return cls(folder)

    @staticmethod
    def cached(root: Path) -> dict[str, int]:
        """The memories (and interrupted generations) under ``root``: folder name → bytes on disk."""
        root = Path(root)
        folders = sorted(path for path in root.iterdir() if path.is_dir()) if root.is_dir() else []
        return {folder.name: sum(file.stat().st_size for file in folder.rglob("*") if file.is_file())
                for folder in folders}

    @staticmethod
    def delete_cached(root: Path) -> dict[str, int]:
        """Remove every memory under ``root`` (each is regenerated from its seed when next needed);
        what was removed, as :meth:`cached` gives it."""
        removed = RandomActionMemory.cached(root)
        for name in removed:
            shutil.rmtree(Path(root) / name)
        return removed

    @classmethod
    def build(cls, spec: MemorySpec, folder: Path, batch_episodes: int = 100, progress: bool = True) -> None:
        """Generate ``spec`` into ``folder``, through a ``.partial-*`` folder of its own that is
        renamed at the end (two processes building the same memory at once each write their own;
        the first rename wins)."""
        folder = Path(folder)
        folder.parent.mkdir(parents=True, exist_ok=True)
        partial = Path(tempfile.mkdtemp(prefix=f"{folder.name}.partial-", dir=folder.parent))
        os.chmod(partial, 0o755)  # mkdtemp's 0700 would hide the memory from other users
        try:
            cls._generate(spec, partial, batch_episodes, progress)
            try:
                os.rename(partial, folder)
            except OSError:  # another process finished the same memory first
                if not (folder / "meta.json").exists():
                    raise
        finally:
            shutil.rmtree(partial, ignore_errors=True)

    @staticmethod
    def _generate(spec: MemorySpec, partial: Path, batch_episodes: int, progress: bool) -> None:
        total = spec.total_episodes * spec.steps
        frame_shape = (IMAGE_SIZE, IMAGE_SIZE) + ((3,) if spec.env == "dart" else ())
        shapes = {"frames": ((total, *frame_shape), np.uint8), "states": ((total, 4), np.float32),
                  "actions": ((total, 2), np.float32), "next_states": ((total, 4), np.float32)}
        arrays = {name: np.lib.format.open_memmap(partial / f"{name}.npy", mode="w+", dtype=dtype, shape=shape)
                  for name, (shape, dtype) in shapes.items()}
        rng = np.random.default_rng([spec.seed, 6, 2])
        frame_sum = np.zeros(frame_shape, np.float64)
        train_episodes = spec.episodes
        bar = tqdm(total=total, desc=f"memory {spec.name}", unit="frame", unit_scale=True, disable=not progress)
        if spec.env == "dart":
            frame_sum = _generate_dart(spec, arrays, rng, bar)
        for first in range(0, spec.total_episodes if spec.env == "planar" else 0, batch_episodes):
            count = min(batch_episodes, spec.total_episodes - first)
            env = PlanarReacherVecEnv(count, observation="both", background_noise=spec.background_noise,
                                      max_episode_steps=spec.steps + 1)  # an episode slot never truncates
            observation, _ = env.reset(seed=int(rng.integers(2**31)))
            # transition t of episode slot e sits at (first + e) * steps + t
            rows = (first + np.arange(count)) * spec.steps
            for t in range(spec.steps):
                actions = rng.uniform(-1.0, 1.0, size=(count, 2)).astype(np.float32)
                next_observation, _, terminated, truncated, info = env.step(actions)
                after = info["final_obs"]["state"] if "final_obs" in info else next_observation["state"]
                arrays["frames"][rows + t] = observation["pixels"][..., 0]
                arrays["states"][rows + t] = observation["state"]
                arrays["actions"][rows + t] = actions
                arrays["next_states"][rows + t] = after
                training = first + np.arange(count) < train_episodes
                frame_sum += observation["pixels"][training, ..., 0].sum(axis=0, dtype=np.float64)
                observation = next_observation
                bar.update(count)
        bar.close()
        for array in arrays.values():
            array.flush()
        del arrays
        np.save(partial / "mean_frame.npy", (frame_sum / (train_episodes * spec.steps) / 255.0).astype(np.float32))
        meta = {"format": FORMAT_VERSION, "spec": spec.__dict__, "frames": total, "frame_shape": list(frame_shape),
                "image_size": IMAGE_SIZE, "mean_frame": "of the training split, in [0, 1]"}
        (partial / "meta.json").write_text(json.dumps(meta, indent=1) + "\n")  # last: the memory is whole


def _generate_dart(spec: MemorySpec, arrays: dict[str, np.ndarray], rng: np.random.Generator, bar: tqdm) -> np.ndarray:
    """The Dart episodes, one after the other (DART steps one world at a time); returns the sum of
    the training split's frames."""
    from reacher.envs.dart import DartReacherEnv

    env = DartReacherEnv(observation="both", max_episode_steps=spec.steps + 1)  # a slot never truncates
    frame_sum = np.zeros((IMAGE_SIZE, IMAGE_SIZE, 3), np.float64)
    for episode in range(spec.total_episodes):
        observation, _ = env.reset(seed=int(rng.integers(2**31)))
        first = episode * spec.steps
        for t in range(spec.steps):
            action = rng.uniform(-1.0, 1.0, size=2).astype(np.float32)
            next_observation, _, terminated, _, _ = env.step(action)
            arrays["frames"][first + t] = observation["pixels"]
            arrays["states"][first + t] = observation["state"]
            arrays["actions"][first + t] = action
            arrays["next_states"][first + t] = next_observation["state"]
            if episode < spec.episodes:
                frame_sum += observation["pixels"]
            observation = env.reset(seed=int(rng.integers(2**31)))[0] if terminated else next_observation
        bar.update(spec.steps)
    return frame_sum
