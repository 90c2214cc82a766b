"""A FIFO replay buffer of policy transitions (AMP pairs and their phases), allocated once."""

from __future__ import annotations

import torch


class ReplayBuffer:
    """Holds the latest ``capacity`` (pair, phase) rows; samples uniformly among those held.

    Args:
        capacity: rows kept.
        dim: pair size (2F).
        device: torch device.
    """

    def __init__(self, capacity: int, dim: int, device: str | torch.device = "cpu"):
        self.capacity = int(capacity)
        self.pairs = torch.zeros(self.capacity, dim, device=device)
        self.phases = torch.zeros(self.capacity, device=device)
        self.next = 0
        self.size = 0

    def insert(self, pairs: torch.Tensor, phases: torch.Tensor) -> None:
        """Append rows, overwriting the oldest when full."""
        n = pairs.shape[0]
        if n >= self.capacity:  # only the newest capacity rows can stay
            pairs, phases, n = pairs[-self.capacity:], phases[-self.capacity:], self.capacity
        idx = (self.next + torch.arange(n, device=self.pairs.device)) % self.capacity
        self.pairs[idx] = pairs.to(self.pairs)
        self.phases[idx] = phases.to(self.phases)
        self.next = int((self.next + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)

    def sample(self, n: int, generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """n rows drawn uniformly (with replacement) from those held."""
        if self.size == 0:
            raise RuntimeError("the replay buffer is empty")
        idx = torch.randint(0, self.size, (n,), generator=generator, device=self.pairs.device)
        return self.pairs[idx], self.phases[idx]
