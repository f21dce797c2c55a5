"""The replay memory of the DDPG baseline: a ring buffer of transitions in one tensor."""

from __future__ import annotations

import torch


class ReplayBuffer:
    """Transitions (s, a, r, s', terminal) in a preallocated ring of ``capacity`` rows on ``device``.

    One row holds all five, so a minibatch is one gather. Sampling is uniform, with replacement,
    from the rows filled so far, drawn from ``generator`` (reproducible).
    """

    def __init__(self, capacity: int, state_dim: int, action_dim: int, device: torch.device | str = "cpu",
                 generator: torch.Generator | None = None) -> None:
        self.capacity, self.state_dim, self.action_dim = capacity, state_dim, action_dim
        self.device = torch.device(device)
        self.rows = torch.zeros(capacity, 2 * state_dim + action_dim + 2, device=self.device)
        self.generator = generator
        self.size = 0
        self.position = 0

    def add(self, state, action, reward: float, next_state, terminal: bool) -> None:
        s, a = self.state_dim, self.action_dim
        row = self.rows[self.position]
        row[:s] = torch.as_tensor(state)
        row[s:s + a] = torch.as_tensor(action)
        row[s + a] = reward
        row[s + a + 1:2 * s + a + 1] = torch.as_tensor(next_state)
        row[-1] = float(terminal)
        self.position = (self.position + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int) -> tuple[torch.Tensor, ...]:
        """(states, actions, rewards, next states, terminal flags) of ``batch_size`` random rows."""
        index = torch.randint(0, self.size, (batch_size,), generator=self.generator, device=self.device)
        batch = self.rows[index]
        s, a = self.state_dim, self.action_dim
        return batch[:, :s], batch[:, s:s + a], batch[:, s + a], batch[:, s + a + 1:2 * s + a + 1], batch[:, -1]

    def state_dict(self) -> dict:
        return {"rows": self.rows[: self.size].cpu().clone(), "size": self.size, "position": self.position}

    def load_state_dict(self, state: dict) -> None:
        self.size, self.position = state["size"], state["position"]
        self.rows[: self.size] = state["rows"].to(self.device)
