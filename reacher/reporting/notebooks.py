"""Executing the notebooks with papermill: one call per notebook, or all of them in order.

    python -m reacher.reporting.notebooks --profile quick [--rerun] [--only 01 04] [--set overrides='{"seed": 3}']

Parameters are checked against each notebook's ``parameters`` cell before it runs, so a
misspelt one is an error instead of papermill's warning. Executed copies (with outputs) go to
``results/<profile>/notebooks/``; the notebooks in ``notebooks/`` stay without outputs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import papermill
from jupyter_client.manager import AsyncKernelManager

from reacher import paths
from reacher.profiles import PROFILES


class LocalKernelManager(AsyncKernelManager):
    """The kernel papermill starts, talking over local sockets (IPC) instead of TCP: it never leaves
    this machine, and the kernel has no unencrypted-TCP warning to print on every notebook run."""

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("transport", "ipc")
        super().__init__(**kwargs)


def notebook_paths() -> list[Path]:
    """Every notebook of the repository, in section order."""
    return sorted(paths.NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))


def run_notebook(notebook: str | Path, output: str | Path | None = None, profile: str = "quick",
                 **parameters: Any) -> Path:
    """Execute ``notebook`` (a path, or a name like ``"01"`` or ``"01_environments"``) with papermill.

    Raises ``ValueError`` for an unknown notebook, profile or parameter. Returns the executed copy.
    """
    path = _find(notebook)
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; expected one of {sorted(PROFILES)}")
    allowed = papermill.inspect_notebook(str(path))
    unknown = sorted(set(parameters) - set(allowed))
    if unknown:
        raise ValueError(f"{path.name} has no parameter(s) {unknown}; expected some of {sorted(allowed)}")
    output = Path(output) if output else paths.results_dir(profile) / "notebooks" / path.name
    output.parent.mkdir(parents=True, exist_ok=True)
    # "python3" is the kernel of the interpreter running this, whichever environment it is
    papermill.execute_notebook(str(path), str(output), parameters={"profile": profile, **parameters},
                               kernel_name="python3", cwd=str(paths.NOTEBOOKS), progress_bar=False,
                               kernel_manager_class="reacher.reporting.notebooks.LocalKernelManager")
    return output


def _find(notebook: str | Path) -> Path:
    path = Path(notebook)
    if path.suffix == ".ipynb" and path.exists():
        return path.resolve()
    matches = [p for p in notebook_paths() if p.stem == str(notebook) or p.stem.split("_")[0] == str(notebook)]
    if len(matches) != 1:
        raise ValueError(f"no notebook {notebook!r}; expected one of {[p.stem for p in notebook_paths()]}")
    return matches[0]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reacher.reporting.notebooks", description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="quick", choices=sorted(PROFILES))
    parser.add_argument("--rerun", action="store_true", help="recompute results that are already cached")
    parser.add_argument("--only", nargs="*", default=None, help="notebook numbers or names (default: all)")
    parser.add_argument("--set", nargs="*", default=[], metavar="NAME=JSON", help="further notebook parameters")
    args = parser.parse_args(argv)
    extra: dict[str, Any] = {}
    for item in args.set:
        name, _, value = item.partition("=")
        try:
            extra[name] = json.loads(value)
        except json.JSONDecodeError:
            extra[name] = value
    notebooks = [_find(n) for n in args.only] if args.only else notebook_paths()
    for path in notebooks:
        parameters = dict(extra)
        if args.rerun and "rerun" in papermill.inspect_notebook(str(path)):
            parameters["rerun"] = True
        print(f"running {path.name} (profile {args.profile})", flush=True)
        output = run_notebook(path, profile=args.profile, **parameters)
        print(f"  executed copy: {output}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
