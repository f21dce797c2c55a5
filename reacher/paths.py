"""Where things live, resolved from the repository root (never from the working directory).

JupyterLab, papermill and pytest each start a notebook in a different working directory, so every
path the package reads or writes is built here. ``REACHER_OUTPUT`` moves the writable trees
(``results/`` and ``figures/``) elsewhere, e.g. into a temporary folder for the smoke tests, so
that they never overwrite the committed artefacts. Everything written there goes through
:func:`write_atomic`: a reader never sees half a file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import BinaryIO, Callable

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


def memories_dir() -> Path:
    """``results/memories/``: the random-action memories, one folder per :class:`MemorySpec` name,
    shared by every profile (a memory's name says all it holds, so quick and full read one copy),
    created on demand. Caches regenerated from their seeds, never committed."""
    path = output_root() / "results" / "memories"
    path.mkdir(parents=True, exist_ok=True)
    return path


def figures_dir(profile: str = "quick") -> Path:
    """``figures/`` for the quick profile (the committed figures the README shows), ``figures/<profile>/``
    for the others (so that a smoke or full run never overwrites them), created on demand."""
    path = output_root() / "figures" / ("" if profile == "quick" else profile)
    path.mkdir(parents=True, exist_ok=True)
    return path


def shown(path: Path) -> Path:
    """``path`` as messages print it: relative to :func:`output_root` where it lies under it, so
    that an executed notebook reads the same in every checkout."""
    path = Path(path).resolve()
    return path.relative_to(output_root()) if path.is_relative_to(output_root()) else path


def write_atomic(path: Path, text: str | bytes | Callable[[BinaryIO], None]) -> None:
    """Write ``text`` (or bytes, or what a function writes into the binary file it is given, such as
    ``torch.save``) to ``path`` through a temporary file and a rename, so a reader never sees half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w" if isinstance(text, str) else "wb") as file:
            if callable(text):
                text(file)
            else:
                file.write(text)
        os.chmod(temporary, 0o644)  # mkstemp's 0600 would hide results from other users
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
