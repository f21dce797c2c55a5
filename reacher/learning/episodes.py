"""The learning record: one row per finished training episode, as every algorithm writes it."""

from __future__ import annotations

from typing import NamedTuple


class Episode(NamedTuple):
    """One finished training episode."""

    episode: int
    """Its index in the record (the order in which episodes finished)."""
    success: bool
    episode_return: float
    length: int
    """Its steps."""
    step: int
    """The global step count T at its end."""
    wall_time: float
    """The training's wall time at its end (seconds, summed over resumptions)."""
    worker: int
    """The worker that played it (0 for the baseline)."""


RECORD_COLUMNS = ["return" if name == "episode_return" else name for name in Episode._fields]
"""The columns of ``train(...).record`` and of a record's ``learning``: :class:`Episode`'s fields in
order, ``return`` for ``episode_return`` (the name committed records use)."""
