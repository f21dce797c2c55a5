"""RemoteEnv: a Gymnasium environment simulated by a :mod:`reacher.simulation.server` over TCP."""

from __future__ import annotations

import builtins
import socket
from typing import Any

import gymnasium as gym
import numpy as np

from reacher.simulation import protocol


class RemoteError(RuntimeError):
    """An error the server reported that has no built-in exception type here."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(f"{kind}: {message}")
        self.kind = kind


class RemoteEnv(gym.Env):
    """The environment ``env_id`` (with ``env_kwargs``) on the server at ``host:port``.

    Behaves as the local environment: same spaces, and for the same seed the same trajectory.
    Errors the server reports are raised as their built-in type where there is one
    (``ValueError`` for a malformed action) and as :class:`RemoteError` otherwise. If the server
    goes away, every call raises ``ConnectionError``.

    :param timeout: seconds to wait for a reply (making an environment starts a process)
    """

    def __init__(self, host: str, port: int, env_id: str, *, timeout: float = 60.0, **env_kwargs: Any) -> None:
        self.address = (host, port)
        self.env_id = env_id
        try:
            self._socket = socket.create_connection(self.address, timeout=timeout)
        except OSError as error:
            raise ConnectionError(f"cannot reach the simulation server at {host}:{port}: {error}") from error
        self._socket.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._pending = False
        self._env: int | None = None
        header, _ = self._request({"op": "make", "env_id": env_id, "kwargs": env_kwargs})
        self._env = header["env"]
        self.observation_space = protocol.space_from_json(header["observation_space"])
        self.action_space = protocol.space_from_json(header["action_space"])
        self.metadata = {"render_modes": header["metadata"]["render_modes"]}
        self.render_mode = header["metadata"]["render_mode"]

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        if options:
            raise ValueError(f"options={options!r}: RemoteEnv passes no reset options to the server")
        header, arrays = self._request({"op": "reset", "env": self._env, "seed": seed})
        return protocol.observation_from_arrays(arrays), header["info"]

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        self.step_async(action)
        return self.step_wait()

    def step_async(self, action: Any) -> None:
        """Send the step request and return at once; :meth:`step_wait` collects the reply."""
        action = np.asarray(action)
        if action.dtype.kind in "iub":  # numbers of another kind are the server's to refuse
            action = action.astype(np.float64)
        self._send({"op": "step", "env": self._env}, {"action": action})

    def step_wait(self) -> tuple[Any, float, bool, bool, dict]:
        header, arrays = self._receive()
        return (protocol.observation_from_arrays(arrays), header["reward"], header["terminated"],
                header["truncated"], header["info"])

    def render(self) -> np.ndarray | None:
        _, arrays = self._request({"op": "render", "env": self._env})
        return arrays.get("frame")

    def close(self) -> None:
        if getattr(self, "_socket", None) is None:
            return
        try:
            if self._env is not None and not self._pending:
                self._request({"op": "close", "env": self._env})
        except (ConnectionError, RemoteError):
            pass
        finally:
            self._socket.close()
            self._socket = None

    def _request(self, header: dict, arrays: dict | None = None) -> tuple[dict, dict]:
        self._send(header, arrays)
        return self._receive()

    def _send(self, header: dict, arrays: dict | None = None) -> None:
        if getattr(self, "_socket", None) is None:
            raise ConnectionError(f"RemoteEnv({self.env_id!r}) is closed")
        if self._pending:
            raise RuntimeError(f"RemoteEnv({self.env_id!r}): a request is still waiting for its reply")
        try:
            self._socket.sendall(protocol.encode(header, arrays))
        except OSError as error:
            raise self._gone(error) from error
        self._pending = True

    def _receive(self) -> tuple[dict, dict]:
        try:
            header, arrays = protocol.receive_frame(self._socket, max_bytes=1 << 26)
        except (OSError, ConnectionError, protocol.ProtocolError) as error:
            raise self._gone(error) from error
        finally:
            self._pending = False
        if not header.get("ok"):
            kind, message = str(header.get("error")), str(header.get("message"))
            error_type = getattr(builtins, kind, None)
            if isinstance(error_type, type) and issubclass(error_type, Exception):
                raise error_type(message)
            raise RemoteError(kind, message)
        return header, arrays

    def _gone(self, error: Exception) -> ConnectionError:
        host, port = self.address
        return ConnectionError(f"the simulation server at {host}:{port} went away ({error})")

    def __del__(self) -> None:
        sock = getattr(self, "_socket", None)
        if sock is not None:
            sock.close()
