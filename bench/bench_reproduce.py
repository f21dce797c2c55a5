"""How long a newcomer's first command takes: ``python3 dev.py reproduce`` in a fresh clone of this
commit, timed from the clone to the last notebook, with whether it left ``git status`` clean.

    python3 bench/bench_reproduce.py            # writes results/quick/reproduce_time.json

The clone is made in a temporary folder with plain ``git clone`` (the committed files only: no
``.venv``, no memories, no executed copies but the committed ones), so setup and the random-action
memories are built as on a new machine. Run it on an idle machine: the load average before and the
most seen during the run are recorded beside the time, and the README's block states them. The
README's results block (``python -m reacher.reporting.readme``) reads the file.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "results" / "quick" / "reproduce_time.json"


def timed(command: list[str], cwd: Path) -> float:
    """Run ``command`` in ``cwd`` (its output passed through) and return its wall seconds."""
    started = time.monotonic()
    subprocess.run(command, cwd=cwd, check=True)
    return time.monotonic() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                            check=True).stdout.strip()
    load_before = os.getloadavg()[0]
    most = [load_before]
    running = threading.Event()

    def watch() -> None:  # the 1-minute load average every 10 s while the clone works
        while not running.wait(10.0):
            most.append(os.getloadavg()[0])

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    with tempfile.TemporaryDirectory() as scratch:
        clone = Path(scratch) / "reacher"
        clone_seconds = timed(["git", "clone", "--quiet", str(ROOT), str(clone)], Path(scratch))
        subprocess.run(["git", "checkout", "--quiet", commit], cwd=clone, check=True)
        setup_seconds = timed([sys.executable, "dev.py", "setup"], clone)
        reproduce_seconds = timed([sys.executable, "dev.py", "reproduce"], clone)
        changed = subprocess.run(["git", "status", "--porcelain"], cwd=clone, capture_output=True, text=True,
                                 check=True).stdout.splitlines()
    running.set()
    watcher.join()
    result = {"commit": commit, "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform()},
              "load_average_before": load_before, "load_average_most": max(most),
              "seconds": {"clone": clone_seconds, "setup": setup_seconds, "reproduce": reproduce_seconds,
                          "total": clone_seconds + setup_seconds + reproduce_seconds},
              "git_status_after": changed}
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
