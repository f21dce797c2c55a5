"""The Ray backend of :func:`reacher.experiments.run_experiments`: each run a Ray task, its files
written by the driver."""

from __future__ import annotations

import os
from typing import Any

from reacher import paths
from reacher.paths import write_atomic
from reacher.experiments.execution import compute_and_save
from reacher.experiments.records import RunRecord
from reacher.experiments.runs import RunSpec, files_of, readiness


def ray_task(spec: RunSpec, inputs: dict[str, bytes]) -> tuple[dict[str, bytes], dict[str, Any]]:
    """A Ray task: put the files of the runs it requires into this machine's results folder,
    compute the run, and return the files it made (relative path → bytes) for the driver to write,
    and its record as a plain dict (:meth:`RunRecord.to_dict`: what travels between machines)."""
    root = paths.results_dir(spec.profile)
    for relative, data in inputs.items():
        if not (root / relative).exists():
            write_atomic(root / relative, data)
    record = compute_and_save(spec)
    return {str(path.relative_to(root)): path.read_bytes() for path in files_of(spec)}, record.to_dict()


def start_ray(address: str | None, cpus: int | None, attempts: int = 3) -> None:
    """Start (or join, with ``address``) a Ray instance, passing on ``REACHER_OUTPUT``. A local start
    that times out is retried: Ray's raylet gives its agents a fixed 15 s to come up, which a busy
    machine can miss (less often since their imports no longer build jsonschema's IRI parsers:
    environment.txt). A failed start's processes are stopped either way; ``ray.shutdown`` does not
    know them, so they would outlive the sweep."""
    import psutil
    import ray

    env = {"REACHER_OUTPUT": os.environ["REACHER_OUTPUT"]} if "REACHER_OUTPUT" in os.environ else {}
    for attempt in range(1, attempts + 1):
        before = {child.pid for child in psutil.Process().children(recursive=True)}
        try:
            ray.init(address=address, num_cpus=cpus, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": env} if env else None, logging_level="ERROR")
            return
        except Exception as error:
            ray.shutdown()
            started = [c for c in psutil.Process().children(recursive=True) if c.pid not in before]
            for child in started:
                try:
                    child.kill()
                except psutil.NoSuchProcess:
                    pass
            psutil.wait_procs(started, timeout=10)
            if address is not None or "timed out during startup" not in str(error) or attempt == attempts:
                where = f"at address={address!r}" if address is not None else "on this machine"
                raise RuntimeError(f"Ray did not start {where} ({attempt} attempt(s)): {error}") from error


def run_on_ray(pending: list[RunSpec], profile: str, cpus: int | None, address: str | None, bar: Any,
               failures: list[str], grace: float = 10.0) -> dict[str, RunRecord]:
    """The Ray backend: each pending run a Ray task asking for its cores (a parallel variant's
    workers, at most a node's CPUs) and a GPU where its device is CUDA; a run starts when the runs
    it requires are written. The tasks return their files and the driver writes them atomically
    into its own results folder, so records land where the sweep was started, whichever machine
    computed them. A task's checkpoints stay on the machine that ran it: a sweep interrupted and
    started again resumes a run from its checkpoint where Ray places it on the same machine (or
    where the machines share the results folder), and starts it anew otherwise. Ctrl-C cancels the
    tasks (a training saves its checkpoint) and waits ``grace`` seconds for them. Returns the records
    of the runs that finished (``str(spec)`` → its record, its ``path`` the driver's file)."""
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        start_ray(address, cpus)
    root = paths.results_dir(profile)
    largest = max(node["Resources"].get("CPU", 1) for node in ray.nodes() if node["Alive"])
    task = ray.remote(max_retries=0)(ray_task)
    running: dict[Any, RunSpec] = {}
    records: dict[str, RunRecord] = {}
    try:
        while pending or running:
            waiting_for = {str(s) for s in [*pending, *running.values()]}
            for spec in list(pending):
                state = readiness(spec, waiting_for)
                if state == "wait":
                    continue
                pending.remove(spec)
                if state != "ready":
                    failures.append(state)
                    bar.update(1)
                    continue
                inputs = {str(path.relative_to(root)): path.read_bytes() for r in spec.requires for path in files_of(r)}
                gpus = 1 if str(spec.config.get("device", "cpu")).startswith("cuda") else 0
                running[task.options(num_cpus=min(spec.cores, largest), num_gpus=gpus).remote(spec, inputs)] = spec
            if not running:
                continue
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                spec = running.pop(ref)
                try:
                    outputs, record = ray.get(ref)
                except ray.exceptions.RayTaskError as error:  # the run raised: report it, keep the others
                    cause = error.cause if error.cause is not None else error
                    failures.append(f"{spec}: {type(cause).__name__}: {cause}")
                except ray.exceptions.RayError as error:  # its worker or node died
                    failures.append(f"{spec}: its Ray task died ({type(error).__name__}); its checkpoint, if any, "
                                    "is kept")
                else:
                    for relative, data in outputs.items():  # the record last: it marks the run finished
                        write_atomic(root / relative, data)
                    records[str(spec)] = RunRecord.from_dict(record, spec.path())
                bar.update(1)
    except BaseException:
        for ref in running:
            ray.cancel(ref)  # a KeyboardInterrupt inside the task: its training checkpoints
        ray.wait(list(running), num_returns=len(running), timeout=grace)
        raise
    finally:
        if started_here:
            ray.shutdown()
    return records
