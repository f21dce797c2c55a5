"""What the experiment runner reads off a learning algorithm's class before it makes one."""

from __future__ import annotations

from typing import Any

from reacher.profiles import Hyperparameters


class Learner:
    """The class attributes and class methods every learning algorithm has; a subclass overrides
    those it differs in (the thesis' baseline has all of these defaults)."""

    parallel = False
    """Whether it trains several workers at once (the thesis' distributed and asynchronous variants)."""
    in_thesis = True
    """Whether the thesis has it (its ablation of the corner policies runs every variant that it has)."""
    frames_only = False
    """Whether it learns from frames only."""
    default_overrides: dict[str, Any] = {}
    """Its own values of :class:`reacher.profiles.Hyperparameters` (none: the thesis')."""

    @classmethod
    def devices_for(cls, hp: Hyperparameters) -> tuple[str, ...]:
        """The devices a run with ``hp`` can use: any."""
        return ("cpu", "cuda")

    @classmethod
    def cores_for(cls, hp: Hyperparameters) -> int:
        """The cores a run with ``hp`` keeps busy: one."""
        return 1
