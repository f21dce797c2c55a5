"""Tables as files: CSV, Markdown and LaTeX under ``results/<profile>/tables/``, written atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pandas as pd

from reacher import paths


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename, so a reader never sees half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w") as file:
            file.write(text)
        os.chmod(temporary, 0o644)  # mkstemp's 0600 would hide results from other users
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def save_table(table: pd.DataFrame, name: str, profile: str, float_format: str = "{:.4g}") -> Path:
    """Write ``name``.csv, .md and .tex for ``profile``; returns the CSV path."""
    folder = paths.results_dir(profile) / "tables"
    csv = folder / f"{name}.csv"
    write_atomic(csv, table.to_csv(index=False))
    write_atomic(csv.with_suffix(".md"), table.to_markdown(index=False, floatfmt=".4g") + "\n")
    write_atomic(csv.with_suffix(".tex"), table.to_latex(index=False, float_format=float_format.format))
    print(f"saved table: {csv}")
    return csv


def hyperparameter_table() -> pd.DataFrame:
    """tab:hyperparameters, generated from :class:`reacher.profiles.Hyperparameters` itself: the
    thesis' rows first, then the settings it left to keras-rl or to us."""
    import dataclasses

    from reacher.profiles import THESIS_HYPERPARAMETERS, Hyperparameters

    hp = Hyperparameters()
    rows = [(THESIS_HYPERPARAMETERS.get(f.name, f.name.replace("_", " ")), str(getattr(hp, f.name)),
             "thesis (tab:hyperparameters)" if f.name in THESIS_HYPERPARAMETERS else "keras-rl / SPEC §3")
            for f in dataclasses.fields(hp)]
    rows.sort(key=lambda row: row[2] != "thesis (tab:hyperparameters)")
    return pd.DataFrame(rows, columns=["parameter", "value", "source"])
