"""The thesis' experiments, each declared once, and the runner that computes their missing runs.

An :class:`Experiment` says what one row of a thesis table trains and tests, on which
environment; its protocol (runs, steps, tests) comes from the profile and its :class:`Method`
(one object per kind of method, in :data:`METHODS`, which also computes its runs). One *run* is
one seed of one configuration; its raw record is a JSON file under
``results/<profile>/<experiment>/``, named after the seed and a hash of the configuration, so that
a changed protocol never reuses a stale run. ::

    run_experiments(["physical_ddpg", "physical_async_ddpg"], "quick")   # only what is missing
    records = load_records("physical_ddpg", "quick")

or from a shell, ``python -m reacher.experiments run physical_ddpg --profile quick``.

Runs go to a pool of processes, one per core by default, each forked from a server that imported
torch and the runner once (fresh as spawned ones, without their seconds of imports); a run of a
parallel variant in worker processes asks for as many cores as it has workers (at most the pool's)
and runs when they are free, one in the lockstep schedule takes one core like any other run. Each
finished run is written atomically at once; a training in progress checkpoints under
``checkpoints/`` beside the records, so a sweep that is interrupted (Ctrl-C, a killed process, a
lost machine) and started again resumes the runs it was in and reruns nothing finished, unless
``force``. A run that fails does not stop the others; the failures are raised together at the end.
"""

from reacher.experiments.catalogue import (
    ABLATION_BASE, ABLATION_BASELINE_CELLS, ABLATION_CELLS, DART, ENCODED, ENDTOEND, EXPERIMENTS, MUJOCO,
    PIXEL_ABLATION, PIXEL_MODELS, PIXELS, PLANAR, SHARED_ENDTOEND, STATE_MODELS, Experiment,
)
from reacher.experiments.cost import SECTION_NOTEBOOKS, protocol_cost
from reacher.experiments.execution import execute_run, provenance
from reacher.experiments.methods import METHODS, Method, evaluation_seed
from reacher.experiments.records import (
    RunRecord, TestResult, learning_records, load_records, read_record, scores_table, trained_state_model,
    write_record,
)
from reacher.experiments.runs import RunSpec, experiment, run_specs
from reacher.experiments.scheduler import BACKENDS, ExperimentError, run_experiments
from reacher.experiments.sections import Section, records_or_quick

__all__ = ["ABLATION_BASE", "ABLATION_BASELINE_CELLS", "ABLATION_CELLS", "BACKENDS", "DART", "ENCODED", "ENDTOEND",
           "EXPERIMENTS", "METHODS", "MUJOCO", "PIXEL_ABLATION", "PIXELS", "PIXEL_MODELS", "PLANAR",
           "SECTION_NOTEBOOKS", "SHARED_ENDTOEND", "STATE_MODELS", "Experiment", "ExperimentError", "Method",
           "RunRecord", "RunSpec", "Section", "TestResult", "evaluation_seed", "execute_run", "experiment",
           "learning_records", "load_records", "protocol_cost", "provenance", "read_record", "records_or_quick",
           "run_experiments", "run_specs", "scores_table", "trained_state_model", "write_record"]
