"""Wire format of the simulation server: length-prefixed frames of JSON and raw numpy arrays.

A frame is::

    magic  b"RCH1"          4 bytes
    length N               4 bytes, unsigned big-endian: the size of the body
    body   N bytes:
        header length H    4 bytes, unsigned big-endian
        header             H bytes, a UTF-8 JSON object
        arrays             the rest: the bytes of the arrays the header lists, one after another

The header may carry ``"arrays": [{"name": ..., "dtype": ..., "shape": [...]}, ...]``; each
array's bytes follow in that order, C order, little-endian, with dtype one of
:data:`ARRAY_DTYPES` and at most :data:`MAX_DIMENSIONS` dimensions. Nothing is ever unpickled:
a frame is JSON and plain numbers, checked before use (:class:`ProtocolError` says what is
wrong). Frames larger than the receiver's limit are refused before they are read.
"""

from __future__ import annotations

import json
import math
import socket
import struct
from typing import Any

import numpy as np

MAGIC = b"RCH1"
PREFIX = struct.Struct(">4sI")
HEADER_LENGTH = struct.Struct(">I")
ARRAY_DTYPES = ("uint8", "int64", "float32", "float64", "bool")
MAX_FRAME_BYTES = 1 << 20
"""Default limit on one frame (a request is an action; a reply a 64×64×3 image at most)."""
MAX_DIMENSIONS = 32
"""Dimensions of one array at most (numpy's own limit is 64, or 32 before numpy 2)."""


class ProtocolError(ValueError):
    """A frame that breaks the format: wrong magic, bad length, bad JSON or bad arrays."""


class FrameTooLarge(ProtocolError):
    """A frame announced a body larger than the receiver accepts."""


def encode(header: dict[str, Any], arrays: dict[str, np.ndarray] | None = None) -> bytes:
    """One frame: ``header`` (JSON-serialisable) and named arrays."""
    arrays = arrays or {}
    described, chunks = [], []
    for name, array in arrays.items():
        array = np.asarray(array, order="C")  # C order; np.ascontiguousarray made a 0-d array 1-d
        dtype = array.dtype.name
        if dtype not in ARRAY_DTYPES:
            raise ProtocolError(f"array {name!r} has dtype {dtype}; the protocol carries {ARRAY_DTYPES}")
        described.append({"name": name, "dtype": dtype, "shape": list(array.shape)})
        chunks.append(array.astype(array.dtype.newbyteorder("<"), copy=False).tobytes())
    if described:
        header = {**header, "arrays": described}
    head = json.dumps(header, allow_nan=False).encode()
    body = HEADER_LENGTH.pack(len(head)) + head + b"".join(chunks)
    return PREFIX.pack(MAGIC, len(body)) + body


def decode_prefix(prefix: bytes, max_bytes: int = MAX_FRAME_BYTES) -> int:
    """The body length announced by an 8-byte prefix, checked against ``max_bytes``."""
    magic, length = PREFIX.unpack(prefix)
    if magic != MAGIC:
        raise ProtocolError(f"frame starts with {magic!r}, expected {MAGIC!r}")
    if length > max_bytes:
        raise FrameTooLarge(f"frame of {length} bytes is larger than the limit of {max_bytes} bytes")
    if length < HEADER_LENGTH.size:
        raise ProtocolError(f"frame of {length} bytes is too short to hold a header")
    return length


def decode_body(body: bytes) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header and the arrays of a frame's body."""
    if len(body) < HEADER_LENGTH.size:
        raise ProtocolError(f"body of {len(body)} bytes is too short to hold the {HEADER_LENGTH.size}-byte "
                            "header length")
    (head_length,) = HEADER_LENGTH.unpack_from(body)
    end = HEADER_LENGTH.size + head_length
    if end > len(body):
        raise ProtocolError(f"header of {head_length} bytes does not fit a body of {len(body)} bytes")
    try:
        header = json.loads(body[HEADER_LENGTH.size:end].decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ProtocolError(f"header is not UTF-8 JSON: {error}") from None
    except (ValueError, RecursionError) as error:  # an integer of over 4300 digits; nesting past the recursion limit
        raise ProtocolError(f"header of {head_length} bytes is JSON that cannot be read ({error}); "
                            f"expected an object of request fields") from None
    if not isinstance(header, dict):
        raise ProtocolError(f"header is a JSON {type(header).__name__}, expected an object")
    arrays: dict[str, np.ndarray] = {}
    offset = end
    descriptions = header.pop("arrays", [])
    if not isinstance(descriptions, list):
        raise ProtocolError("'arrays' must be a list of {name, dtype, shape}")
    for item in descriptions:
        if not (isinstance(item, dict) and isinstance(item.get("name"), str) and item.get("dtype") in ARRAY_DTYPES
                and isinstance(item.get("shape"), list)
                and all(isinstance(n, int) and not isinstance(n, bool) and 0 <= n <= 1 << 24 for n in item["shape"])):
            raise ProtocolError(f"bad array description {item!r}; expected name, dtype in {ARRAY_DTYPES} and a shape")
        if len(item["shape"]) > MAX_DIMENSIONS:
            raise ProtocolError(f"array {item['name']!r} has {len(item['shape'])} dimensions; the protocol carries at "
                                f"most {MAX_DIMENSIONS}")
        dtype = np.dtype(item["dtype"]).newbyteorder("<")
        size = math.prod(item["shape"]) * dtype.itemsize  # Python ints: a declared shape cannot overflow
        if offset + size > len(body):
            raise ProtocolError(f"array {item['name']!r} needs {size} bytes, the frame has {len(body) - offset} left")
        extent = math.prod(max(n, 1) for n in item["shape"]) * dtype.itemsize  # numpy's limit, empty arrays too
        if extent > np.iinfo(np.intp).max:
            raise ProtocolError(f"array {item['name']!r} of shape {item['shape']} spans {extent} bytes without its "
                                f"zeros; numpy holds at most {np.iinfo(np.intp).max}")
        arrays[item["name"]] = np.frombuffer(body, dtype=dtype, count=size // dtype.itemsize, offset=offset) \
            .reshape(item["shape"]).astype(dtype.newbyteorder("="))
        offset += size
    if offset != len(body):
        raise ProtocolError(f"{len(body) - offset} bytes follow the arrays the header lists")
    return header, arrays


def receive_exactly(sock: socket.socket, count: int) -> bytes:
    """``count`` bytes from a blocking socket; ``ConnectionError`` if it closes first."""
    chunks, remaining = [], count
    while remaining:
        chunk = sock.recv(min(remaining, 1 << 16))
        if not chunk:
            raise ConnectionError("connection closed by the peer")
        chunks.append(chunk)
        remaining -= len(chunk)
    return b"".join(chunks)


def receive_frame(sock: socket.socket,
                  max_bytes: int = MAX_FRAME_BYTES) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """One frame from a blocking socket."""
    length = decode_prefix(receive_exactly(sock, PREFIX.size), max_bytes)
    return decode_body(receive_exactly(sock, length))


def space_to_json(space: Any) -> dict[str, Any]:
    """A Gymnasium Box or Dict space as JSON (what a client needs to rebuild it)."""
    from gymnasium import spaces

    if isinstance(space, spaces.Box):
        low, high = space.low, space.high
        same = np.all(low == low.flat[0]) and np.all(high == high.flat[0])
        return {"type": "Box", "shape": list(space.shape), "dtype": space.dtype.name,
                "low": float(low.flat[0]) if same else low.tolist(),
                "high": float(high.flat[0]) if same else high.tolist()}
    if isinstance(space, spaces.Dict):
        return {"type": "Dict", "spaces": {key: space_to_json(value) for key, value in space.spaces.items()}}
    raise ProtocolError(f"the protocol carries Box and Dict spaces, not {type(space).__name__}")


def space_from_json(description: dict[str, Any]) -> Any:
    from gymnasium import spaces

    if description.get("type") == "Box":
        dtype = np.dtype(description["dtype"])
        bound = lambda value: np.asarray(value, dtype=dtype) if isinstance(value, list) else value  # noqa: E731
        return spaces.Box(bound(description["low"]), bound(description["high"]), shape=tuple(description["shape"]),
                          dtype=dtype)
    if description.get("type") == "Dict":
        return spaces.Dict({key: space_from_json(value) for key, value in description["spaces"].items()})
    raise ProtocolError(f"unknown space description {description!r}")


def observation_arrays(observation: Any) -> dict[str, np.ndarray]:
    """An observation (an array, or a dict of arrays) as named arrays ``obs`` or ``obs.<key>``."""
    if isinstance(observation, dict):
        return {f"obs.{key}": np.asarray(value) for key, value in observation.items()}
    return {"obs": np.asarray(observation)}


def observation_from_arrays(arrays: dict[str, np.ndarray]) -> Any:
    if "obs" in arrays:
        return arrays["obs"]
    return {name[4:]: value for name, value in arrays.items() if name.startswith("obs.")}


def json_info(info: dict[str, Any]) -> dict[str, Any]:
    """The JSON-representable part of an ``info`` dict (numbers, flags, strings)."""
    result = {}
    for key, value in info.items():
        if isinstance(value, (bool, np.bool_)):
            result[key] = bool(value)
        elif isinstance(value, (int, np.integer)):
            result[key] = int(value)
        elif isinstance(value, (float, np.floating)) and np.isfinite(value):
            result[key] = float(value)
        elif isinstance(value, str):
            result[key] = value
    return result
