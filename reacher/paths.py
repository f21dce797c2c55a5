"""Where things live, resolved from the repository root (never from the working directory).

JupyterLab, papermill and pytest each start a notebook in a different working directory, so every
path the package reads or writes is built here. ``REACHER_OUTPUT`` moves the writable trees
(``results/`` and ``figures/``) elsewhere, e.g. into a temporary folder for the smoke tests, so
that they never overwrite the committed artefacts.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT: Path = Path(__file__).resolve().parent.parent
NOTEBOOKS: Path = ROOT / "notebooks"
BENCH: Path = ROOT / "bench"


def output_root() -> Path:
    """The folder that holds ``results/`` and ``figures/`` (``$REACHER_OUTPUT`` or the repository)."""
    return Path(os.environ.get("REACHER_OUTPUT", ROOT)).resolve()


def results_dir(profile: str) -> Path:
    """``results/<profile>/``, created on demand."""
    path = output_root() / "results" / profile
    path.mkdir(parents=True, exist_ok=True)
    return path


def figures_dir(profile: str = "quick") -> Path:
    """``figures/`` for the quick profile (the committed figures the README shows), ``figures/<profile>/``
    for the others (so that a smoke or full run never overwrites them), created on demand."""
    path = output_root() / "figures" / ("" if profile == "quick" else profile)
    path.mkdir(parents=True, exist_ok=True)
    return path
