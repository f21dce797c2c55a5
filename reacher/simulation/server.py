"""The simulation server of thesis 5.2.2: environments served over TCP to many clients at once.

    python -m reacher.server --host 127.0.0.1 --port 5555

Each client asks for an environment by registered id (``reacher/...``) and keyword arguments and
gets a unique id bound to an instance of its own, which runs in a process of its own
(:class:`reacher.simulation.async_environment.AsyncEnvironment`), so clients simulate in parallel and a crashing
environment takes nobody else down. :class:`reacher.simulation.remote.RemoteEnv` is the client.

Protocol
--------
Frames are those of :mod:`reacher.simulation.protocol` (length-prefixed JSON header plus raw arrays; never
pickle). A connection carries one request at a time; every request gets one reply.

==========  ==========================================  ===========================================
``op``      request fields (arrays)                     reply fields (arrays)
==========  ==========================================  ===========================================
``make``    ``env_id``, ``kwargs`` (a JSON object)      ``env``, ``observation_space``,
                                                        ``action_space``, ``metadata``
``reset``   ``env``, ``seed`` (int or null)             ``info`` (``obs`` or ``obs.<key>``)
``step``    ``env`` (``action``: float32 or float64)    ``reward``, ``terminated``, ``truncated``,
                                                        ``info`` (``obs`` or ``obs.<key>``)
``render``  ``env``                                     (``frame``)
``close``   ``env``                                     —
==========  ==========================================  ===========================================

Every reply has ``"ok": true``, or ``"ok": false`` with ``"error"`` (a kind such as
``ValueError``, ``UnknownEnvironment``, ``LimitExceeded``, ``ProtocolError``) and ``"message"``.

Errors
------
An unknown ``op``, an unknown or foreign environment id, an id outside ``reacher/``, a step
before reset, an action of the wrong shape or dtype or with NaN: an error reply, and the
connection goes on. A frame that cannot be decoded (wrong magic, a body over the frame limit,
a header that is not JSON): an error reply, then the connection is closed, since the stream can
no longer be trusted. Limits bound what a slow or hostile client can make the server hold:
frame size, environments per connection and in all, connections, and an idle timeout after which
a silent (or trickling) connection is closed. A client that disconnects frees its environments.
"""

from __future__ import annotations

import argparse
import asyncio
import concurrent.futures
import itertools
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from reacher.simulation import protocol
from reacher.simulation.async_environment import AsyncEnvironment, WorkerDiedError


@dataclass(frozen=True)
class ServerLimits:
    """What one server holds at most."""

    max_frame_bytes: int = protocol.MAX_FRAME_BYTES
    max_connections: int = 64
    max_envs_per_connection: int = 16
    max_envs: int = 64
    idle_timeout: float = 600.0
    """Seconds a connection may stay silent, or take to deliver one frame."""


class ClientError(Exception):
    """A request that cannot be served; becomes an error reply of kind ``kind``."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


class SimulationServer:
    """A TCP simulation server; ``start()`` serves from a background thread, ``stop()`` ends it.

    :param host: address to listen on (loopback by default)
    :param port: port, or 0 for any free one (see :attr:`address`)
    :param limits: :class:`ServerLimits`
    :param allowed_prefix: environment ids a client may ask for start with this
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0, limits: ServerLimits = ServerLimits(),
                 allowed_prefix: str = "reacher/") -> None:
        self.host, self.port, self.limits, self.allowed_prefix = host, port, limits, allowed_prefix
        self._ids = itertools.count(1)
        self._env_count = 0
        self._connections = 0
        self._executor = concurrent.futures.ThreadPoolExecutor(max_workers=limits.max_envs + 4,
                                                               thread_name_prefix="simulation")
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: asyncio.base_events.Server | None = None
        self._address: tuple[str, int] | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._handlers: set[asyncio.Task] = set()
        self._writers: set[asyncio.StreamWriter] = set()

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) that the server listens on."""
        if self._address is None:
            raise RuntimeError("the server has not started")
        return self._address

    @property
    def environments(self) -> int:
        """Environments currently hosted."""
        return self._env_count

    def start(self) -> SimulationServer:
        self._thread = threading.Thread(target=self._run, name="SimulationServer", daemon=True)
        self._thread.start()
        self._ready.wait(30)
        if self._server is None:
            raise RuntimeError(f"the simulation server could not listen on {self.host}:{self.port}")
        return self

    def stop(self) -> None:
        if self._loop is not None and self._thread is not None:
            self._loop.call_soon_threadsafe(self._shutdown_event.set)
            self._thread.join(30)
        self._executor.shutdown(wait=True)

    def serve_forever(self) -> None:
        """Serve in this thread until interrupted."""
        try:
            self._run()
        except KeyboardInterrupt:
            pass

    def __enter__(self) -> SimulationServer:
        return self.start()

    def __exit__(self, *exc_info: Any) -> None:
        self.stop()

    def _run(self) -> None:
        asyncio.run(self._main())

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._shutdown_event = asyncio.Event()
        self._server = await asyncio.start_server(self._serve, self.host, self.port,
                                                  limit=self.limits.max_frame_bytes + protocol.PREFIX.size)
        self._address = self._server.sockets[0].getsockname()[:2]
        print(f"simulation server listening on {self._address[0]}:{self._address[1]}", flush=True)
        self._ready.set()
        async with self._server:
            await self._shutdown_event.wait()
            self._server.close()
            # end every connection, so that each frees its environments before the loop stops
            for writer in list(self._writers):
                writer.close()
            await asyncio.gather(*self._handlers, return_exceptions=True)

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        envs: dict[int, AsyncEnvironment] = {}
        self._connections += 1
        self._handlers.add(asyncio.current_task())
        self._writers.add(writer)
        try:
            if self._connections > self.limits.max_connections:
                await self._reply(writer, self._error("LimitExceeded", f"the server serves at most "
                                                       f"{self.limits.max_connections} connections"))
                return
            while True:
                try:
                    header, arrays = await self._read_frame(reader)
                except protocol.ProtocolError as error:
                    await self._reply(writer, self._error("ProtocolError", f"{error}; closing the connection"))
                    return
                except (asyncio.IncompleteReadError, ConnectionError, asyncio.TimeoutError):
                    return  # gone, or silent for too long
                try:
                    reply = await self._handle(header, arrays, envs)
                except ClientError as error:
                    reply = self._error(error.kind, str(error))
                await self._reply(writer, reply)
        except asyncio.CancelledError:
            pass  # the server is stopping; the environments are freed below all the same
        finally:
            self._connections -= 1
            self._writers.discard(writer)
            for env in envs.values():
                await self._release(env)
            # only now: a stop() that comes while the environments are being freed waits for this
            # handler, instead of ending the loop and cancelling it with environments still running
            self._handlers.discard(asyncio.current_task())
            writer.close()
            try:
                await writer.wait_closed()
            except (ConnectionError, OSError):
                pass

    async def _read_frame(self, reader: asyncio.StreamReader) -> tuple[dict, dict]:
        timeout = self.limits.idle_timeout
        prefix = await asyncio.wait_for(reader.readexactly(protocol.PREFIX.size), timeout)
        length = protocol.decode_prefix(prefix, self.limits.max_frame_bytes)
        return protocol.decode_body(await asyncio.wait_for(reader.readexactly(length), timeout))

    @staticmethod
    def _error(kind: str, message: str) -> tuple[dict, dict]:
        return {"ok": False, "error": kind, "message": message}, {}

    @staticmethod
    async def _reply(writer: asyncio.StreamWriter, reply: tuple[dict, dict]) -> None:
        try:
            writer.write(protocol.encode(*reply))
            await writer.drain()  # a client that does not read stalls only its own connection
        except (ConnectionError, OSError):
            pass

    async def _call(self, function: Any, *args: Any) -> Any:
        return await asyncio.get_running_loop().run_in_executor(self._executor, function, *args)

    async def _release(self, env: AsyncEnvironment) -> None:
        self._env_count -= 1
        await self._call(env.close)

    async def _handle(self, header: dict, arrays: dict, envs: dict[int, AsyncEnvironment]) -> tuple[dict, dict]:
        op = header.get("op")
        if op == "make":
            return await self._make(header, envs)
        if op not in ("reset", "step", "render", "close"):
            raise ClientError("UnknownOperation", f"op={op!r}; expected one of make, reset, step, render, close")
        env_id = header.get("env")
        if type(env_id) is not int or env_id not in envs:  # a JSON list or object is not even hashable
            raise ClientError("UnknownEnvironment", f"env={env_id!r} is not an environment of this connection "
                                                    f"(yours: {sorted(envs)})")
        env = envs[env_id]
        try:
            if op == "close":
                del envs[env_id]
                await self._release(env)
                return {"ok": True}, {}
            if op == "reset":
                seed = header.get("seed")
                if not (seed is None or (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0)):
                    raise ClientError("ValueError", f"seed={seed!r}; expected a non-negative int or null")
                observation, info = await self._call(lambda: env.reset(seed=seed))
                return {"ok": True, "info": protocol.json_info(info)}, protocol.observation_arrays(observation)
            if op == "render":
                frame = await self._call(env.render)
                return {"ok": True}, ({} if frame is None else {"frame": np.asarray(frame)})
            action = self._checked_action(arrays.get("action"), env)
            observation, reward, terminated, truncated, info = await self._call(env.step, action)
            return ({"ok": True, "reward": float(reward), "terminated": bool(terminated), "truncated": bool(truncated),
                     "info": protocol.json_info(info)}, protocol.observation_arrays(observation))
        except WorkerDiedError as error:
            envs.pop(env_id, None)
            self._env_count -= 1
            raise ClientError("WorkerDied", str(error)) from None
        except ClientError:
            raise
        except Exception as error:  # noqa: BLE001  (the environment's own error, for the client)
            raise ClientError(type(error).__name__, str(error)) from None

    async def _make(self, header: dict, envs: dict[int, AsyncEnvironment]) -> tuple[dict, dict]:
        env_name, kwargs = header.get("env_id"), header.get("kwargs", {})
        if not isinstance(env_name, str) or not env_name.startswith(self.allowed_prefix):
            raise ClientError("UnknownEnvironmentId", f"env_id={env_name!r}; this server makes environments whose id "
                                                      f"starts with {self.allowed_prefix!r}")
        if not isinstance(kwargs, dict):
            raise ClientError("ValueError", f"kwargs={kwargs!r}; expected a JSON object")
        if len(envs) >= self.limits.max_envs_per_connection or self._env_count >= self.limits.max_envs:
            raise ClientError("LimitExceeded", f"at most {self.limits.max_envs_per_connection} environments per "
                                               f"connection and {self.limits.max_envs} in all")
        self._env_count += 1
        try:
            env = await self._call(lambda: AsyncEnvironment(env_name, **kwargs))
        except Exception as error:  # noqa: BLE001
            self._env_count -= 1
            raise ClientError(type(error).__name__, f"cannot make {env_name!r} with {kwargs}: {error}") from None
        env_id = next(self._ids)
        envs[env_id] = env
        metadata = {"render_modes": list(env.metadata.get("render_modes", [])), "render_mode": env.render_mode}
        return {"ok": True, "env": env_id, "observation_space": protocol.space_to_json(env.observation_space),
                "action_space": protocol.space_to_json(env.action_space), "metadata": metadata}, {}

    @staticmethod
    def _checked_action(action: np.ndarray | None, env: AsyncEnvironment) -> np.ndarray:
        shape = env.action_space.shape
        if action is None:
            raise ClientError("ValueError", f"step needs an array named 'action' of shape {shape}")
        if action.dtype.name not in ("float32", "float64"):
            raise ClientError("ValueError", f"action has dtype {action.dtype.name}; expected float32 or float64")
        if action.shape != shape:
            raise ClientError("ValueError", f"action has shape {action.shape}; expected {shape}")
        if not np.all(np.isfinite(action)):
            raise ClientError("ValueError", f"action {action.tolist()} contains NaN or infinite values")
        return action


class ServerProcess:
    """``python -m reacher.server`` in a process of its own, on a free port of ``host``.

    ``address`` is where it listens; ``stop()`` (or leaving a ``with`` block) ends it.
    """

    def __init__(self, host: str = "127.0.0.1", *extra_args: str) -> None:
        import subprocess
        import sys

        self.process = subprocess.Popen([sys.executable, "-m", "reacher.server", "--host", host, "--port", "0",
                                         *extra_args],
                                        stdout=subprocess.PIPE, text=True)
        line = self.process.stdout.readline()  # "simulation server listening on HOST:PORT"
        if "listening on" not in line:
            self.stop()
            raise RuntimeError(f"the server process did not start: {line!r}")
        address = line.rsplit(" ", 1)[1].strip()
        self.address = (address.rsplit(":", 1)[0], int(address.rsplit(":", 1)[1]))

    def stop(self) -> None:
        self.process.terminate()
        try:
            self.process.wait(10)
        except Exception:  # noqa: BLE001
            self.process.kill()
            self.process.wait()
        self.process.stdout.close()

    def __enter__(self) -> ServerProcess:
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self.stop()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m reacher.server", description="The reacher simulation server.",
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on (0.0.0.0: every interface)")
    parser.add_argument("--port", type=int, default=5555, help="TCP port to listen on")
    parser.add_argument("--max-envs", type=int, default=ServerLimits.max_envs,
                        help="environments open at once over all connections; more are refused")
    parser.add_argument("--max-connections", type=int, default=ServerLimits.max_connections,
                        help="clients connected at once; more are refused")
    parser.add_argument("--idle-timeout", type=float, default=ServerLimits.idle_timeout,
                        help="seconds a connection may stay silent before the server closes it")
    args = parser.parse_args(argv)
    limits = ServerLimits(max_envs=args.max_envs, max_connections=args.max_connections, idle_timeout=args.idle_timeout)
    SimulationServer(args.host, args.port, limits).serve_forever()


if __name__ == "__main__":
    main()
