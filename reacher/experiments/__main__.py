"""``python -m reacher.experiments``: list the declared experiments, or compute the missing runs of some."""

from __future__ import annotations

import argparse
import math
import signal
import sys

from reacher.experiments.catalogue import EXPERIMENTS
from reacher.experiments.records import read_record
from reacher.experiments.runs import RunSpec, run_specs
from reacher.experiments.scheduler import BACKENDS, ExperimentError, run_experiments
from reacher.learning.checkpoints import load_checkpoint
from reacher.paths import memories_dir
from reacher.profiles import get_profile, parse_settings, profile_forms
from reacher.representations import RandomActionMemory


def progress_so_far(spec: RunSpec) -> str | None:
    """How far a run without a record got, as its checkpoint says (a sweep resumes it from there):
    ``"130,000 of 200,000 steps"``; None where it has no checkpoint."""
    # the run's own checkpoint; before it exists, the one of its early stage (the diagnostics' step)
    try:
        saved = next((state for state in map(load_checkpoint, spec.checkpoints()) if state is not None), None)
    except ValueError as error:
        return f"none readable: {error}"
    if saved is None:
        return None
    for unit, total in (("step", "steps"), ("batches", "batches")):
        if unit in saved and total in spec.config:
            return f"{saved[unit]:,} of {spec.config[total]:,} {total}"
    return "a checkpoint"


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m reacher.experiments",
                                     description="the thesis' experiments: list them, or compute their missing runs")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="compute the missing runs of experiments")
    run.add_argument("names", nargs="+", choices=sorted(EXPERIMENTS), metavar="EXPERIMENT")
    run.add_argument("--profile", default="quick")
    run.add_argument("--processes", type=int, default=None)
    run.add_argument("--force", action="store_true")
    run.add_argument("--device", default="cpu")
    run.add_argument("--backend", default="pool", choices=BACKENDS, help="a process pool here, or Ray tasks")
    run.add_argument("--address", default=None, help="the Ray cluster (HOST:PORT or auto) for --backend ray")
    run.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="replace one number of the profile, e.g. --set physical_runs=5")
    listing = commands.add_parser("list", help="list the declared experiments, with their runs found and expected")
    listing.add_argument("--profile", default="quick")
    listing.add_argument("--device", default="cpu")
    memories = commands.add_parser("memories", help="the random-action memories cached on disk (notebooks 05 and 06) "
                                   "and their size; --delete removes them (regenerated from their seeds when needed)")
    memories.add_argument("--delete", action="store_true")
    args = parser.parse_args(argv)
    if args.command == "memories":
        found = (RandomActionMemory.delete_cached if args.delete else RandomActionMemory.cached)(memories_dir())
        for name, size in found.items():
            print(f"{'deleted ' if args.delete else ''}{name:45s} {size / 2**20:9,.1f} MiB")
        print(f"{'deleted' if args.delete else 'in all'}: {len(found)} memories, {sum(found.values()) / 2**30:.2f} GiB "
              f"under {memories_dir()}")
        return
    if args.command == "list":
        try:
            profile = get_profile(args.profile)
        except ValueError as error:
            sys.exit(f"error: {error}")
        for name, declared in EXPERIMENTS.items():
            specs = run_specs(declared, profile, args.device)
            found, damaged = 0, []
            for spec in (spec for spec in specs if spec.path().exists()):
                try:
                    read_record(spec.path())
                    found += 1
                except ValueError:
                    damaged.append(spec.path().name)
            resumed = [where for spec in specs if not spec.path().exists() and (where := progress_so_far(spec))]
            print(f"{name:40s} {declared.label} ({declared.method}, {declared.env_id}, thesis "
                  f"{declared.thesis_section}) {found}/{len(specs)}"
                  + (f"; {len(resumed)} to resume: {', '.join(resumed)}" if resumed else "")
                  + (f"; damaged, to delete or rerun with --force: {', '.join(damaged)}" if damaged else ""))
        return
    # `kill`, a cluster's scheduler or a session's end sends SIGTERM: stop the pool's runs as Ctrl-C does,
    # or its processes go on computing the runs in progress and those queued behind them
    signal.signal(signal.SIGTERM, _interrupt)
    # a shell script's `cmd &` starts it with SIGINT ignored: `kill -INT` stops it as Ctrl-C does all the same
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        profile = get_profile(args.profile)
        profile = get_profile(args.profile, **parse_settings(args.set, profile_forms(profile)))
        run_experiments(args.names, profile, args.processes, args.force, args.device, backend=args.backend,
                        address=args.address, core_hours=math.inf)  # named: asked for
    except KeyboardInterrupt:
        sys.exit("interrupted: finished runs are kept, runs in progress resume from their checkpoints")
    except (ValueError, ExperimentError) as error:
        sys.exit(f"error: {error}")


if __name__ == "__main__":
    main()
