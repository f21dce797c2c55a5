"""The replay memory of the DDPG baseline: a ring buffer of transitions in one tensor, or, for
frames (thesis 6.3, end to end), in uint8 tensors of frames beside one of the rest; the memory of
a parallel worker with replay (beyond the thesis), which keeps n-step returns; and the vectorised
learner's. All of them are a :class:`RingMemory`: one ring, one draw, one state dict."""

from __future__ import annotations

import zlib

import numpy as np
import torch


def _packed(values: torch.Tensor) -> torch.Tensor | bytes:
    """``values`` as a state dict keeps them, on the CPU: uint8 frames zlib-compressed (mostly black:
    100 000 of them take 16 MB, not 400, so a long run's checkpoint can travel to the next machine),
    anything else as a copy."""
    values = values.cpu()
    return zlib.compress(values.numpy().tobytes(), 1) if values.dtype == torch.uint8 else values.clone()


def _unpacked(saved: torch.Tensor | bytes, shape: tuple[int, ...]) -> torch.Tensor:
    """What :func:`_packed` gave, as a tensor of ``shape`` (checkpoints of frames written before the
    compression hold plain tensors)."""
    if isinstance(saved, bytes):
        return torch.from_numpy(np.frombuffer(zlib.decompress(saved), dtype=np.uint8).copy()).reshape(shape)
    return saved


class RingMemory:
    """The core of the memories below: the tensors named ``NAMES`` hold one ring of ``capacity`` rows
    on ``device`` (a new row replaces the oldest), rows are drawn uniformly, with replacement, from
    those filled so far by ``generator`` (reproducible), and the filled rows are the state dict."""

    NAMES: tuple[str, ...] = ()

    def __init__(self, capacity: int, device: torch.device | str = "cpu",
                 generator: torch.Generator | None = None) -> None:
        self.capacity, self.device, self.generator = capacity, torch.device(device), generator
        self.size = 0
        self.position = 0

    def advance(self) -> None:
        """The row at ``position`` is written: move on to the next (the oldest once the ring is full)."""
        self.position = (self.position + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def draw(self, batch_size: int) -> torch.Tensor:
        """``batch_size`` random indices of filled rows."""
        return torch.randint(0, self.size, (batch_size,), generator=self.generator, device=self.device)

    def state_dict(self) -> dict:
        return {**{name: _packed(getattr(self, name)[: self.size]) for name in self.NAMES},
                "size": self.size, "position": self.position}

    def load_state_dict(self, state: dict) -> None:
        self.size, self.position = state["size"], state["position"]
        for name in self.NAMES:
            target = getattr(self, name)
            target[: self.size] = _unpacked(state[name], (self.size, *target.shape[1:])).to(self.device)


class ReplayBuffer(RingMemory):
    """Transitions (s, a, r, s', terminal) in a :class:`RingMemory` of ``capacity`` rows on ``device``.

    One row holds all five, so a minibatch is one gather.
    """

    NAMES = ("rows",)

    def __init__(self, capacity: int, state_dim: int, action_dim: int, device: torch.device | str = "cpu",
                 generator: torch.Generator | None = None) -> None:
        super().__init__(capacity, device, generator)
        self.state_dim, self.action_dim = state_dim, action_dim
        self.rows = torch.zeros(capacity, 2 * state_dim + action_dim + 2, device=self.device)

    def add(self, state, action, reward: float, next_state, terminal: bool) -> None:
        s, a = self.state_dim, self.action_dim
        row = self.rows[self.position]
        row[:s] = torch.as_tensor(state)
        row[s:s + a] = torch.as_tensor(action)
        row[s + a] = reward
        row[s + a + 1:2 * s + a + 1] = torch.as_tensor(next_state)
        row[-1] = float(terminal)
        self.advance()

    def sample(self, batch_size: int) -> tuple[torch.Tensor, ...]:
        """(states, actions, rewards, next states, terminal flags) of ``batch_size`` random rows."""
        batch = self.rows[self.draw(batch_size)]
        s, a = self.state_dim, self.action_dim
        return batch[:, :s], batch[:, s:s + a], batch[:, s + a], batch[:, s + a + 1:2 * s + a + 1], batch[:, -1]


class ReturnTargets:
    """A parallel worker's own memory (``Hyperparameters.worker_replay``): rows (s_i, a_i, G_i, s_b, c_i)
    whose target, computed when the row is drawn, is G_i + c_i Q⁻(s_b, μ⁻(s_b)). For the distributed
    variant's one-step targets G_i = r_{i+1}, s_b = s_{i+1} and c_i = γ; for the asynchronous
    variant's n-step returns G_i sums the discounted rewards up to the bootstrap state s_b = s_t
    and c_i = γ^(t−i). c_i = 0 where s_b is terminal. (The memory's terminal column holds c_i.)"""

    def add(self, state, action, discounted_rewards: float, bootstrap_state, continuation: float) -> None:
        super().add(state, action, discounted_rewards, bootstrap_state, continuation)  # type: ignore[misc]

    def sample_targets(self, batch_size: int, actor_target: torch.nn.Module,
                       critic_target: torch.nn.Module) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(states, actions, targets G + c Q⁻(s_b, μ⁻(s_b))) of ``batch_size`` random rows."""
        states, actions, rewards, bootstrap_states, continuations = self.sample(batch_size)  # type: ignore[attr-defined]
        with torch.no_grad():
            targets = rewards + continuations * critic_target(bootstrap_states, actor_target(bootstrap_states))
        return states, actions, targets


class ReturnReplayBuffer(ReturnTargets, ReplayBuffer):
    """:class:`ReturnTargets` on state vectors, in :class:`ReplayBuffer`'s rows."""


class FrameReplayBuffer(RingMemory):
    """:class:`ReplayBuffer`'s interface for frame observations: the frames s and s' as uint8
    (capacity, H, W, C) tensors (a quarter of float32's memory: 100 000 transitions of 64×64 grey
    frames take 0.8 GB), actions, rewards and terminal flags in a float row beside them."""

    NAMES = ("frames", "next_frames", "rows")

    def __init__(self, capacity: int, frame_shape: tuple[int, ...], action_dim: int,
                 device: torch.device | str = "cpu", generator: torch.Generator | None = None) -> None:
        super().__init__(capacity, device, generator)
        self.action_dim = action_dim
        # empty, not zeros: only the rows filled are ever read, and zeroing 0.8 GB took seconds a run
        self.frames = torch.empty(capacity, *frame_shape, dtype=torch.uint8, device=self.device)
        self.next_frames = torch.empty_like(self.frames)
        self.rows = torch.zeros(capacity, action_dim + 2, device=self.device)

    def add(self, state, action, reward: float, next_state, terminal: bool) -> None:
        a = self.action_dim
        self.frames[self.position] = torch.as_tensor(state)
        self.next_frames[self.position] = torch.as_tensor(next_state)
        row = self.rows[self.position]
        row[:a] = torch.as_tensor(action)
        row[a] = reward
        row[a + 1] = float(terminal)
        self.advance()

    def sample(self, batch_size: int) -> tuple[torch.Tensor, ...]:
        """(frames, actions, rewards, next frames, terminal flags) of ``batch_size`` random rows."""
        index = self.draw(batch_size)
        rows, a = self.rows[index], self.action_dim
        return self.frames[index], rows[:, :a], rows[:, a], self.next_frames[index], rows[:, a + 1]

    def state_dict(self) -> dict:
        # frame_shape: read by the code before RingMemory, which reshaped the frames by it
        return {**super().state_dict(), "frame_shape": tuple(self.frames.shape[1:])}


class NStepReturns:
    """One episode's transitions as n-step rows (s_i, a_i, G_i, s_b, c_i): G_i sums the discounted
    rewards of up to ``n`` steps from i, s_b is the state after the last of them and c_i = γ^k the
    discount of the bootstrap from it (0 where s_b is terminal). A row leaves as soon as its n
    rewards are in, and the rest at the episode's end, shorter (Sutton & Barto 7.1; DrQ-v2)."""

    def __init__(self, n: int, gamma: float) -> None:
        if not (isinstance(n, int) and n > 0):
            raise ValueError(f"n_step={n!r}; expected a positive int")
        self.n, self.gamma = n, gamma
        self.pending: list[tuple] = []

    def add(self, state, action, reward: float, next_state, terminated: bool, episode_over: bool) -> list[tuple]:
        """The rows complete after this step (the episode's last ones where ``episode_over``)."""
        self.pending.append((state, action, float(reward)))
        rows = []
        while self.pending and (len(self.pending) == self.n or episode_over):
            discounted = sum(self.gamma ** k * r for k, (_, _, r) in enumerate(self.pending))
            continuation = 0.0 if terminated else self.gamma ** len(self.pending)
            s, a, _ = self.pending.pop(0)
            rows.append((s, a, discounted, next_state, continuation))
        return rows


class VectorReplayBuffer(RingMemory):
    """The vectorised learner's memory: ``num_envs`` arms' transitions in time-major rings
    (T, num_envs, ...), the n-step return of a drawn row summed when it is drawn (FastTD3, Parallel
    Q-Learning): G = Σ_{k<m} γ^k r_{t+k} over the m ≤ n steps before its episode ends, bootstrapped
    from the state after them with c = γ^m (0 where the episode terminated). Observations keep
    their dtype (uint8 frames: a quarter of float32's memory). The ring's ``capacity`` counts vector
    steps (``capacity`` transitions // ``num_envs``)."""

    NAMES = ("observations", "next_observations", "actions", "rewards", "terminated", "ended")

    def __init__(self, capacity: int, num_envs: int, observation_shape: tuple[int, ...], observation_dtype: torch.dtype,
                 action_dim: int, n_step: int, gamma: float, device: torch.device | str = "cpu",
                 generator: torch.Generator | None = None) -> None:
        if capacity // num_envs <= n_step:
            raise ValueError(f"replay_size={capacity} holds {capacity // num_envs} steps of {num_envs} arms; "
                             f"expected more than n_step={n_step}")
        super().__init__(capacity // num_envs, device, generator)
        self.num_envs, self.n, self.gamma = num_envs, n_step, gamma
        shape = (self.capacity, num_envs)
        self.observations = torch.empty(*shape, *observation_shape, dtype=observation_dtype, device=self.device)
        self.next_observations = torch.empty_like(self.observations)
        self.actions = torch.zeros(*shape, action_dim, device=self.device)
        self.rewards = torch.zeros(shape, device=self.device)
        self.terminated = torch.zeros(shape, device=self.device)
        self.ended = torch.zeros(shape, device=self.device)  # terminated or truncated

    def add(self, observations, actions, rewards, next_observations, terminated, truncated) -> None:
        """One vector step: each arm's s, a, r, the s' before any reset, and its flags."""
        t = self.position
        self.observations[t] = torch.as_tensor(observations, device=self.device)
        self.next_observations[t] = torch.as_tensor(next_observations, device=self.device)
        self.actions[t] = torch.as_tensor(actions, dtype=torch.float32, device=self.device)
        self.rewards[t] = torch.as_tensor(rewards, dtype=torch.float32, device=self.device)
        terminated = torch.as_tensor(terminated, device=self.device)
        self.terminated[t] = terminated.float()
        self.ended[t] = (terminated | torch.as_tensor(truncated, device=self.device)).float()
        self.advance()

    def sample(self, batch_size: int) -> tuple[torch.Tensor, ...]:
        """(s, a, G, s_b, c) of ``batch_size`` rows drawn uniformly from those with n steps after them."""
        if self.size <= self.n:
            raise ValueError(f"the memory holds {self.size} steps; sampling needs more than n_step={self.n}")
        oldest = self.position if self.size == self.capacity else 0
        t = (oldest + torch.randint(0, self.size - self.n + 1, (batch_size,), generator=self.generator,
                                    device=self.device)) % self.capacity
        arm = torch.randint(0, self.num_envs, (batch_size,), generator=self.generator, device=self.device)
        returns = torch.zeros(batch_size, device=self.device)
        bootstrap = torch.zeros(batch_size, dtype=torch.long, device=self.device)
        continuation = torch.zeros(batch_size, device=self.device)
        open_, discount = torch.ones(batch_size, dtype=torch.bool, device=self.device), 1.0
        for k in range(self.n):
            tk = (t + k) % self.capacity
            returns += open_ * discount * self.rewards[tk, arm]
            discount *= self.gamma
            closes = open_ & ((self.ended[tk, arm] > 0) | (k == self.n - 1))
            bootstrap = torch.where(closes, tk, bootstrap)
            continuation = torch.where(closes, discount * (1.0 - self.terminated[tk, arm]), continuation)
            open_ = open_ & ~closes
        return (self.observations[t, arm], self.actions[t, arm], returns, self.next_observations[bootstrap, arm],
                continuation)


class FrameReturnReplayBuffer(ReturnTargets, FrameReplayBuffer):
    """:class:`ReturnTargets` on frames (beyond the thesis: per-worker replay end to end), s_i and s_b
    kept as uint8 frames."""
