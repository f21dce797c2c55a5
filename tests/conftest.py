import os
import time

import psutil
import pytest
import torch

from reacher.device import one_torch_thread
from reacher.registry import register_environments


def pytest_configure(config: pytest.Config) -> None:
    # the tests make the package's environments by their Gymnasium ids
    register_environments()
    # test processes side by side (pyproject's -n 2) share the cores: each takes its share of torch
    # threads, and so do the notebook kernels and commands it starts; on 2 cores two threads beside a
    # busy process made a pixel DDPG step 6.5x slower than one
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if workers > 1:
        threads = max(1, (os.cpu_count() or 1) // workers)
        torch.set_num_threads(threads)
        os.environ["OMP_NUM_THREADS"] = str(threads)


SLOWEST_FIRST = (
    "tests/test_learning.py::test_baseline_beats_every_corner",
    "tests/test_notebooks.py::test_notebook_runs_at_smoke_profile_and_writes_its_figures[06_pixels]",
    "tests/test_notebooks.py::test_notebook_runs_at_smoke_profile_and_writes_its_figures[04_physical_states]",
    "tests/test_notebooks.py::test_notebook_runs_at_smoke_profile_and_writes_its_figures[05_pretraining]",
    "tests/test_jupyterlab.py",
    "tests/test_notebooks.py::test_notebook_runs_at_smoke_profile_and_writes_its_figures[03_training_algorithms]",
    "tests/test_ray_backend.py::test_a_smoke_sweep_on_ray",
    "tests/test_notebooks.py::test_notebook_runs_at_smoke",
    "tests/test_pixel_learner.py::test_the_pixel_learners_actions_answer_the_frame_where_the_thesis_actor_saturates",
    "tests/test_pixel_learner.py::test_a_pixel_run_keeps_its_learning_curve_across_an_interruption",
)
"""Minutes each, longest first: the two test processes (pyproject's ``-n 2 --dist load``) draw from
one queue, each holding the test it runs and the next (the first two went to one process, the
next two to the other), so these start as soon as a process is free and the processes end near
together (31 s and 23 s apart in two whole runs). Split into halves up front (``worksteal``), all
of them fell to one process, which ran them one after another."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    def rank(item: pytest.Item) -> int:
        return next((i for i, prefix in enumerate(SLOWEST_FIRST) if item.nodeid.startswith(prefix)), len(SLOWEST_FIRST))

    items.sort(key=rank)  # stable: otherwise in file order


def is_fork_server(process: psutil.Process) -> bool:
    """The server that forks the parallel variants' workers (``worker_context``), which lives as
    long as the process that started it. The workers forked from it carry its command line too:
    they are its children."""
    parent = process.parent()
    return "multiprocessing.forkserver" in " ".join(process.cmdline()) and not (
        parent and "multiprocessing.forkserver" in " ".join(parent.cmdline()))


def live_children() -> list[psutil.Process]:
    """Child processes of this test process, less multiprocessing's resource tracker and fork server."""
    children = []
    for child in psutil.Process().children(recursive=True):
        try:
            if (child.status() != psutil.STATUS_ZOMBIE and "resource_tracker" not in " ".join(child.cmdline())
                    and not is_fork_server(child)):
                children.append(child)
        except psutil.NoSuchProcess:
            pass
    return children


@pytest.fixture
def no_orphans():
    """Fails the test if it leaves child processes behind, after 30 s of grace: the wait ends as soon
    as they are gone, and a busy machine can take seconds to end a stopped process (Ray's, say)."""
    yield
    deadline = time.monotonic() + 30
    while live_children() and time.monotonic() < deadline:
        time.sleep(0.1)
    left = live_children()
    assert not left, f"orphaned processes: {[(p.pid, p.cmdline()) for p in left]}"


@pytest.fixture
def one_thread():
    """Torch on one thread, as the calibration and the experiment runner: a seeded run on the CPU
    is reproducible for a given number of threads, and only for it."""
    with one_torch_thread():
        yield
