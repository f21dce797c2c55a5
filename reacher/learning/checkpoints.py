"""Checkpoints of a training in progress: written whole or not at all, read back on the CPU."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from reacher.paths import write_atomic
from reacher.profiles import Hyperparameters


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """``torch.save`` through a temporary file and a rename: a checkpoint is whole or absent."""
    write_atomic(Path(path), lambda file: torch.save(state, file))


def load_checkpoint(path: Path | None) -> dict[str, Any] | None:
    """The state saved at ``path`` (None where there is none); ``ValueError`` naming the file where
    it cannot be read (a copy cut short)."""
    if path is None or not Path(path).exists():
        return None
    try:
        return torch.load(path, map_location="cpu", weights_only=False)
    except (RuntimeError, EOFError, OSError, ValueError) as error:
        raise ValueError(f"{path} is a damaged checkpoint ({error}); delete it to start its run afresh, "
                         "or run its experiment with --force") from None


SCHEDULE_WORDS = {"processes": "a run of worker processes", "lockstep": "a lockstep run"}


def check_resumable(saved: dict[str, Any], path: Path | None, schedule: str, hp: Hyperparameters) -> None:
    """``ValueError`` unless the parallel run ``saved`` at ``path`` was written by ``schedule`` (a checkpoint
    without one is the process schedule's, written before the lockstep one existed) with ``hp``."""
    written = saved.get("schedule", "processes")
    if written != schedule:
        raise ValueError(f"the checkpoint {path} was written by the {written} schedule; it cannot resume "
                         f"{SCHEDULE_WORDS[schedule]} (delete it to start anew)")
    if saved["hyperparameters"] != hp:
        raise ValueError(f"the checkpoint was written with {saved['hyperparameters']}, not {hp}")
