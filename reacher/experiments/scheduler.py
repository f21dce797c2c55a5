"""The sweep: the missing runs of some experiments on a process pool (or Ray), interruptible and
resumable, within a cost limit."""

from __future__ import annotations

import concurrent.futures as futures
import math
import os
import signal
import time

from tqdm.auto import tqdm

from reacher.experiments.catalogue import Experiment
from reacher.experiments.cost import protocol_cost
from reacher.experiments.execution import compute_and_save
from reacher.experiments.ray_backend import run_on_ray
from reacher.experiments.records import RunRecord, read_record
from reacher.experiments.runs import RunSpec, experiment, readiness, run_specs
from reacher.learning.algorithms.workers import worker_context
from reacher.profiles import Profile, as_profile, profile_settings


POOL_PRELOAD = ("reacher.experiments.execution",)
"""What the fork server imports for the pool beyond the workers' modules: what a run imports."""


class ExperimentError(RuntimeError):
    """Some runs failed; every other run's record was written."""


def _prepare_pool_process(environment: dict[str, str], folder: str) -> None:
    """Pool initialiser. The process is forked from a server that keeps the environment and folder
    it started with: the run gets the parent's as they are now (``REACHER_OUTPUT``, say). SIGINT
    raises KeyboardInterrupt in a run even where the sweep was started with SIGINT ignored (a
    background job), so that :func:`_stop` lets trainings checkpoint."""
    os.environ.clear()
    os.environ.update(environment)
    os.chdir(folder)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _stop(pool: futures.ProcessPoolExecutor, grace: float = 10.0) -> None:
    """Stop the pool's runs now: SIGINT first, so that trainings save a last checkpoint and the
    parallel variants stop their workers, then SIGKILL what is left after ``grace`` seconds."""
    processes = list((pool._processes or {}).values())  # noqa: SLF001 (no public way to reach them)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            os.kill(process.pid, signal.SIGINT)
    deadline = time.monotonic() + grace
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join()


BACKENDS = ("pool", "ray")


def run_experiments(names: list[str | Experiment] | str, profile: str | Profile = "quick", processes: int | None = None,
                    force: bool = False, device: str = "cpu", progress: bool = True, backend: str = "pool",
                    address: str | None = None, core_hours: float | None = None) -> dict[str, list[RunRecord]]:
    """Compute the missing runs of the experiments ``names`` and return every run's record (experiment
    name → its records in run order): those computed now as their runs returned them, the others
    read from their files.

    :param processes: size of the process pool (default: one per core); with ``backend="ray"`` and
        no ``address``, the CPUs of the local Ray instance started for the sweep
    :param force: rerun finished runs too (their records are replaced when the new ones finish)
    :param backend: ``"pool"`` (processes on this machine, forked from a fresh server) or ``"ray"``
        (Ray tasks, on a local instance or on the cluster at ``address``; see :func:`run_on_ray`)
    :param address: a Ray cluster's address (``"HOST:PORT"`` or ``"auto"``), for ``backend="ray"``
    :param core_hours: compute missing runs only as long as their estimated cost
        (:func:`protocol_cost`, from the quick records) adds up to at most this; the others are
        listed with their cost and not computed. None: the profile's ``unasked_core_hours``
        (unlimited at smoke and quick, 0.1 at full); unlimited with ``force``.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r}; expected one of {BACKENDS}")
    if address is not None and backend != "ray":
        raise ValueError(f"address={address!r} is for backend='ray', not {backend!r}")
    profile = as_profile(profile)
    experiments = [experiment(name) for name in ([names] if isinstance(names, (str, Experiment)) else names)]
    if processes is None:
        processes = os.cpu_count() or 1
    if not (isinstance(processes, int) and processes > 0):
        raise ValueError(f"processes={processes!r}; expected a positive int (or None: one per core)")
    requested = [spec for declared in experiments for spec in run_specs(declared, profile, device)]
    specs = list({str(spec): spec for spec in [r for spec in requested for r in spec.requires] + requested}.values())
    pending = [spec for spec in specs if force or not spec.path().exists()]
    limit = math.inf if force else profile.unasked_core_hours if core_hours is None else core_hours
    if pending and math.isfinite(limit):
        pending = _affordable(pending, profile, limit)
    if force:
        for spec in pending:
            for progress in spec.progress_files():
                progress.unlink(missing_ok=True)
    failures: list[str] = []
    computed: dict[str, RunRecord] = {}  # str(spec) → the record its run returned
    bar = tqdm(total=len(specs), initial=len(specs) - len(pending), desc=f"runs ({profile.name})", unit="run",
               disable=not progress)
    if backend == "ray":
        try:
            if pending:  # a finished sweep is read back without starting Ray
                computed = run_on_ray(pending, profile.name, processes if address is None else None, address, bar,
                                      failures)
        finally:
            bar.close()
        if failures:
            raise ExperimentError(f"{len(failures)} of {len(specs)} runs failed:\n" + "\n".join(failures))
        return _records(experiments, profile, device, computed)
    running: dict[futures.Future, RunSpec] = {}

    def new_pool() -> futures.ProcessPoolExecutor:
        # forked from the server that imported torch and the runner once, not spawned: a spawned
        # process imported them anew for every pool (bench/bench_worker_start.py)
        return futures.ProcessPoolExecutor(processes, mp_context=worker_context(POOL_PRELOAD),
                                           initializer=_prepare_pool_process, initargs=(dict(os.environ), os.getcwd()))

    pool, broken = new_pool(), False
    try:
        while pending or running:
            busy = sum(min(s.cores, processes) for s in running.values())
            waiting_for = {str(s) for s in [*pending, *running.values()]}
            # start every pending run that fits into the free cores (a big one waits for an empty pool)
            # and whose required runs are written
            for spec in list(pending) if not broken else []:
                need = min(spec.cores, processes)
                state = readiness(spec, waiting_for)
                if state == "wait":
                    continue
                if state != "ready":
                    pending.remove(spec)
                    failures.append(state)
                    bar.update(1)
                    continue
                if busy + need <= processes:
                    running[pool.submit(compute_and_save, spec)] = spec
                    pending.remove(spec)
                    busy += need
            done, _ = futures.wait(running, return_when=futures.FIRST_COMPLETED) if running else (set(), set())
            for future in done:
                spec = running.pop(future)
                try:
                    computed[str(spec)] = future.result()
                except futures.process.BrokenProcessPool:
                    broken = True
                    failures.append(f"{spec}: its process died (its checkpoint, if any, is kept)")
                except Exception as error:  # one failed run must not lose the others
                    failures.append(f"{spec}: {type(error).__name__}: {error}")
                bar.update(1)
            if broken and not running:  # a killed process breaks the whole pool: start a new one
                pool.shutdown(wait=False)
                pool, broken = new_pool(), False
    except BaseException:  # Ctrl-C (a Jupyter interrupt reaches this process only) or an error here
        _stop(pool)
        raise
    finally:
        bar.close()
    pool.shutdown()
    if failures:
        raise ExperimentError(f"{len(failures)} of {len(specs)} runs failed:\n" + "\n".join(failures))
    return _records(experiments, profile, device, computed)


def _records(experiments: list[Experiment], profile: Profile, device: str,
             computed: dict[str, RunRecord]) -> dict[str, list[RunRecord]]:
    """Each experiment's records in run order, as :func:`~reacher.experiments.records.load_records`
    reads them: those of ``computed`` (``str(spec)`` → the record its run returned) as they are, the
    others read from their files (runs finished before; those without a file are left out)."""
    return {declared.name: [computed[str(spec)] if str(spec) in computed else read_record(spec.path())
                            for spec in run_specs(declared, profile, device)
                            if str(spec) in computed or spec.path().exists()]
            for declared in experiments}


def _affordable(pending: list[RunSpec], profile: Profile, limit: float) -> list[RunSpec]:
    """The runs of ``pending`` of the experiments whose missing runs' estimated core-hours, added
    up experiment by experiment, stay within ``limit`` (an experiment is computed whole or not at
    all; one without an estimate, or that needs a run left out, is left out); the others are
    printed with their cost and how to start them."""
    names = list(dict.fromkeys(spec.experiment.name for spec in pending))
    cost = protocol_cost("quick", profile, names).set_index("experiment")
    per_run = (cost["core-hours"] / cost["runs"]).to_dict()
    chosen: list[RunSpec] = []
    left: list[RunSpec] = []
    total = 0.0
    for name in names:
        runs = [spec for spec in pending if spec.experiment.name == name]
        estimate = len(runs) * per_run.get(name, math.nan)
        if math.isnan(estimate) or total + estimate > limit or any(r in left for s in runs for r in s.requires):
            left += runs
        else:
            chosen += runs
            total += estimate
    if left:
        lines = []
        for name in dict.fromkeys(spec.experiment.name for spec in left):
            n, hours = sum(s.experiment.name == name for s in left), per_run.get(name, math.nan)
            lines.append(f"  {name}: {n} run{'s' * (n > 1)}, "
                         + (f"≈ {n * hours:.1f} core-hours" if not math.isnan(hours) else "cost not measured"))
        # the settings that make these runs' keys go on the command line (a run asked for by name has no limit)
        settings = "".join(f" --set {item}" for item in profile_settings(profile, frozenset({"unasked_core_hours"})))
        print(f"not computed at profile {profile.name!r} (a notebook starts at most {limit:g} estimated core-hours "
              f"by itself):\n" + "\n".join(lines) + f"\nstart them by name: python -m reacher.experiments run "
              f"{' '.join(dict.fromkeys(s.experiment.name for s in left))} --profile {profile.name}{settings}",
              flush=True)
    return chosen
