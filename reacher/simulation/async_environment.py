"""Environments in processes of their own (thesis 5.2.2, lst:asyncEnvironment).

Python's global interpreter lock runs the simulations of one process one after another, so the
thesis gave every environment a process of its own, started with ``spawn``: ``fork`` would copy
the parent's memory (large network parameters included) into every simulator.
:class:`AsyncEnvironment` does the same behind the Gymnasium interface; :func:`step_all` steps
many of them at once; :func:`child_memory` measures the thesis' reason for ``spawn``.

Parent and worker talk over a pipe with pickled tuples. Both ends are this package's own
processes, so pickle is safe here (the network server never unpickles, see
:mod:`reacher.simulation.server`).
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import time
import traceback
import weakref
from typing import Any, Sequence

import gymnasium as gym
import numpy as np

from reacher.registry import make_env


class WorkerDiedError(RuntimeError):
    """The process behind an :class:`AsyncEnvironment` is gone."""


def _worker(connection: multiprocessing.connection.Connection, env_id: str, env_kwargs: dict) -> None:
    try:
        env = make_env(env_id, **env_kwargs)
        connection.send(("ok", (env.observation_space, env.action_space, env.metadata, env.render_mode)))
    except Exception as error:  # noqa: BLE001  (reported to the parent, which raises it)
        connection.send(("error", _portable(error)))
        return
    while True:
        try:
            command, args = connection.recv()
        except (EOFError, KeyboardInterrupt):
            break
        try:
            if command == "close":
                env.close()
                connection.send(("ok", None))
                break
            result = getattr(env, command)(*args[0], **args[1])
            connection.send(("ok", result))
        except Exception as error:  # noqa: BLE001
            connection.send(("error", _portable(error)))


def _portable(error: Exception) -> Exception:
    """``error`` if it pickles, else a RuntimeError with its text; the worker's traceback attached."""
    import pickle

    detail = "".join(traceback.format_exception(error))
    try:
        pickle.dumps(error)
    except Exception:  # noqa: BLE001
        error = RuntimeError(f"{type(error).__name__}: {error}")
    error.worker_traceback = detail  # type: ignore[attr-defined]
    return error


def _shutdown(process: multiprocessing.Process, connection: multiprocessing.connection.Connection) -> None:
    """Stop a worker for good: ask, then terminate, then kill. Safe to call twice."""
    if process.is_alive():
        try:
            connection.send(("close", ((), {})))
            if connection.poll(2.0):
                connection.recv()
        except (OSError, EOFError):
            pass
        process.join(2.0)
    if process.is_alive():
        process.terminate()
        process.join(2.0)
    if process.is_alive():
        process.kill()
        process.join()
    connection.close()


class AsyncEnvironment(gym.Env):
    """A registered environment (``env_id`` and keyword arguments) run in a spawned process.

    Spaces, ``reset``, ``step``, ``render`` and ``close`` behave as for the local environment;
    errors raised in the worker are raised here with their type and message. If the worker dies,
    the next call raises :class:`WorkerDiedError` as soon as the process is gone (no hang). The
    worker is stopped by ``close()``, on leaving a ``with`` block, or when this object is
    garbage-collected.

    :param env_id: a registered Gymnasium id, e.g. ``"reacher/PlanarReacher-v0"``
    :param timeout: seconds to wait for a reply from a living worker before raising ``TimeoutError``
    :param env_kwargs: passed to ``gymnasium.make``
    """

    def __init__(self, env_id: str, *, timeout: float | None = None, **env_kwargs: Any) -> None:
        self.env_id, self.env_kwargs, self.timeout = env_id, env_kwargs, timeout
        context = multiprocessing.get_context("spawn")
        self._connection, child = context.Pipe()
        self.process = context.Process(target=_worker, args=(child, env_id, env_kwargs), daemon=True,
                                       name=f"AsyncEnvironment({env_id})")
        self.process.start()
        child.close()
        self._finalizer = weakref.finalize(self, _shutdown, self.process, self._connection)
        self._waiting = False
        try:
            self.observation_space, self.action_space, self.metadata, self.render_mode = self._receive()
        except BaseException:
            self.close()
            raise

    @property
    def pid(self) -> int | None:
        return self.process.pid

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        return self._call("reset", seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        self.step_async(action)
        return self.step_wait()

    def step_async(self, action: Any) -> None:
        """Send ``action`` and return at once; :meth:`step_wait` collects the result."""
        self._send("step", (np.asarray(action),), {})

    def step_wait(self) -> tuple[Any, float, bool, bool, dict]:
        return self._receive()

    def render(self) -> Any:
        return self._call("render")

    def close(self) -> None:
        self._finalizer()

    def _call(self, command: str, *args: Any, **kwargs: Any) -> Any:
        self._send(command, args, kwargs)
        return self._receive()

    def _send(self, command: str, args: tuple, kwargs: dict) -> None:
        if not self._finalizer.alive:
            raise RuntimeError(f"{self!r} is closed")
        if self._waiting:
            raise RuntimeError(f"{self!r}: {command} while a step is still being waited for")
        try:
            self._connection.send((command, (args, kwargs)))
        except (BrokenPipeError, ConnectionResetError, EOFError) as error:
            raise self._died() from error
        self._waiting = True

    def _receive(self) -> Any:
        start = time.monotonic()
        while True:
            # wake up for a reply or for the worker's death, whichever comes first
            ready = multiprocessing.connection.wait([self._connection, self.process.sentinel], timeout=1.0)
            if self._connection in ready:
                try:
                    status, payload = self._connection.recv()
                except (EOFError, ConnectionResetError) as error:
                    raise self._died() from error
                break
            if self.process.sentinel in ready or not self.process.is_alive():
                raise self._died()
            if self.timeout is not None and time.monotonic() - start > self.timeout:
                raise TimeoutError(f"{self!r} gave no reply within {self.timeout} s")
        self._waiting = False
        if status == "error":
            raise payload
        return payload

    def _died(self) -> WorkerDiedError:
        self.process.join(0.5)
        code = self.process.exitcode
        self._finalizer()
        return WorkerDiedError(f"the worker process {self.process.pid} of {self.env_id} died (exit code {code}); "
                               f"create a new AsyncEnvironment to go on")

    def __repr__(self) -> str:
        return f"AsyncEnvironment({self.env_id!r}, pid={self.process.pid})"


def step_all(envs: Sequence[Any], actions: Sequence[Any]) -> list[tuple]:
    """Step every environment with its action, all at once where they can (``step_async``)."""
    if len(envs) != len(actions):
        raise ValueError(f"got {len(actions)} actions for {len(envs)} environments")
    asynchronous = [hasattr(env, "step_async") for env in envs]
    for env, action, is_async in zip(envs, actions, asynchronous):
        if is_async:
            env.step_async(action)
    return [env.step_wait() if is_async else env.step(action)
            for env, action, is_async in zip(envs, actions, asynchronous)]


def _hold_still(connection: multiprocessing.connection.Connection) -> None:
    connection.send(os.getpid())
    connection.recv()  # until the parent has measured


def child_memory(start_method: str, parent_bytes: int, parent_writes: bool = False) -> dict[str, float]:
    """Memory of a fresh child process while the parent holds ``parent_bytes`` in a torch tensor.

    Returns the child's resident set size and its unique set size (pages only it holds) in MiB,
    and how long the child took to start. With ``fork`` the child shares the parent's pages:
    they count in its RSS, and once the parent writes to them (as training does with its
    parameters, every update) the child keeps the old ones to itself (``parent_writes``), one
    copy per simulator. With ``spawn`` the child is a fresh interpreter.
    """
    import psutil
    import torch

    if start_method not in ("fork", "spawn", "forkserver"):
        raise ValueError(f"start_method={start_method!r}; expected 'fork', 'spawn' or 'forkserver'")
    ballast = torch.ones(parent_bytes // 4, dtype=torch.float32)  # touched, so resident in the parent
    context = multiprocessing.get_context(start_method)
    parent_end, child_end = context.Pipe()
    start = time.perf_counter()
    process = context.Process(target=_hold_still, args=(child_end,))
    process.start()
    pid = parent_end.recv()
    started = time.perf_counter() - start
    if parent_writes:
        ballast.add_(1.0)
    try:
        info = psutil.Process(pid).memory_full_info()
        return {"start method": start_method, "parent writes": parent_writes,
                "parent holds (MiB)": parent_bytes / 2**20,
                "child RSS (MiB)": info.rss / 2**20, "child USS (MiB)": info.uss / 2**20, "start (s)": started}
    finally:
        parent_end.send(None)
        process.join()
        del ballast
