#!/usr/bin/env python3
"""Set up the project and run its main job or its tests, on a machine with only Python 3.11+ and pip.

    python3 dev.py reproduce [--profile quick] [--rerun] [--only 01]   # every notebook, in order
    python3 dev.py test [pytest arguments]                             # ruff check, then the test suite
    python3 dev.py setup                                               # only the environment

Each command first makes sure that ``.venv`` exists and holds exactly ``environment.txt`` and the
package (editable), and that the Jupyter kernel "Python (reacher)" is registered for JupyterLab.
The install is redone only when ``environment.txt``, ``pyproject.toml`` or this file change. The
kernel lives inside ``.venv`` (``--sys-prefix``), so each clone has its own.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
PYTHON = VENV / "bin" / "python"
STAMP = VENV / ".reacher-installed"
INSTALL_INPUTS = ("environment.txt", "pyproject.toml", "dev.py")
"""The install is redone when one of these changes."""


def run(*command: str | Path) -> None:
    print("+", " ".join(map(str, command)), flush=True)
    subprocess.run([str(c) for c in command], cwd=ROOT, check=True)


def setup() -> None:
    if sys.version_info < (3, 11):
        sys.exit(f"reacher needs Python 3.11 or newer; this is {sys.version.split()[0]}")
    wanted = hashlib.sha256(b"".join((ROOT / name).read_bytes() for name in INSTALL_INPUTS)).hexdigest()
    if STAMP.exists() and STAMP.read_text() == wanted and PYTHON.exists():
        return
    if not PYTHON.exists():
        print(f"creating {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    run(PYTHON, "-m", "pip", "install", "--quiet", "-r", "environment.txt")
    run(PYTHON, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "-e", ".")
    # inside .venv, where this clone's JupyterLab and papermill look: a kernel in the user's global
    # folder would point every clone at whichever clone registered it last
    run(PYTHON, "-m", "ipykernel", "install", "--sys-prefix", "--name", "reacher", "--display-name", "Python (reacher)")
    STAMP.write_text(wanted)


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in ("setup", "reproduce", "test"):
        print(__doc__)
        return 2
    setup()
    command, rest = argv[0], argv[1:]
    if command == "reproduce":
        return subprocess.run([str(PYTHON), "-m", "reacher.reporting.notebooks", *rest], cwd=ROOT).returncode
    if command == "test":
        # the linter first (seconds; its rules and files are in pyproject.toml): a finding fails the
        # command before the long test run starts
        linted = subprocess.run([str(PYTHON), "-m", "ruff", "check"], cwd=ROOT).returncode
        if linted != 0:
            return linted
        return subprocess.run([str(PYTHON), "-m", "pytest", *rest], cwd=ROOT).returncode
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
