"""Property-based tests (Hypothesis) of the wire format's decoder and of a running simulation server.

The promise: the server answers every frame, or closes the connection, with a reason. The decoder
turns any bytes into a message or a :class:`~reacher.simulation.protocol.ProtocolError`, nothing
else, in bounded time and memory; and a real server (``python -m reacher.server`` in a process of
its own, on loopback) answers each generated frame sent on a fresh connection with a well-formed
reply, or with a clean close, while another client keeps stepping its environment and gets a local
run's every number.

Every test runs a fixed number of cases (``max_examples``, stated in its docstring, plus the
listed ``@example`` frames that once broke it) and is deterministic: ``derandomize=True`` draws
the same cases in every run (CI's too), and ``database=None`` replays no stored failure.
Frames never make a ``reacher/`` environment (each would start a process); the well-behaved
client's environment is the one this file makes.
"""

from __future__ import annotations

import json
import math
import re
import socket
import struct
import subprocess
import sys
import threading
import time
import tracemalloc
from datetime import timedelta
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import psutil
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import reacher
from reacher.simulation import protocol

PLANAR = "reacher/PlanarReacher-v0"
REPLY_TIMEOUT = 5.0
"""Seconds a frame may take to be answered or its connection closed."""

DECODER_EXAMPLES, ROUND_TRIP_EXAMPLES, SERVER_EXAMPLES = 600, 200, 250
FUZZ_SETTINGS = dict(derandomize=True, database=None,
                     suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                            HealthCheck.large_base_example])


# ----- frames: valid, and wrong in every part -----

def spawns(header: dict) -> bool:
    """Whether the server would make (start a process for) an environment for this header."""
    env_id = header.get("env_id")
    return header.get("op") == "make" and isinstance(env_id, str) and env_id.startswith("reacher/")


def mostly(right: st.SearchStrategy, wrong: st.SearchStrategy, share: int = 8) -> st.SearchStrategy:
    """``right`` in ``share`` of 10 draws, ``wrong`` in the rest (shrinking towards ``right``): a
    frame wrong in one part at a time reaches the checks behind the first."""
    return st.integers(0, 9).flatmap(lambda draw: right if draw < share else wrong)


json_scalars = (st.none() | st.booleans() | st.integers(-2**70, 2**70)
                | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=8))
json_values = st.recursive(json_scalars, lambda inner: st.lists(inner, max_size=3)
                           | st.dictionaries(st.text(max_size=4), inner, max_size=3), max_leaves=6)
dimensions = mostly(st.integers(1, 3),
                    st.sampled_from([0, 1 << 24, (1 << 24) + 1, 1 << 63, -1, True, 1.0, "2", None]))
shapes = mostly(st.lists(dimensions, max_size=4), st.one_of(
    st.sampled_from([31, 32, 33, 64, 65, 70]).flatmap(  # the protocol carries 32 dimensions, numpy 64
        lambda n: st.lists(st.sampled_from([1, 0]), min_size=n, max_size=n)),
    st.lists(st.sampled_from([1 << 24, 2]), min_size=1, max_size=4),  # far more bytes than any frame holds
    st.integers(1, 5).flatmap(lambda n: st.permutations([0] + [1 << 24] * n)),  # numpy's limit counts these
    json_values), share=5)
WRONG_DTYPES = ("float16", "int32", "uint64", "complex64", "<f4", ">f8", "object", "U8", "V16", "", "float")
descriptions = mostly(st.fixed_dictionaries({
    "name": mostly(st.text(max_size=6), json_values, share=9),
    "dtype": mostly(st.sampled_from(protocol.ARRAY_DTYPES), st.sampled_from(WRONG_DTYPES) | json_values),
    "shape": shapes,
}), st.fixed_dictionaries({}, optional={"name": json_values, "dtype": json_values, "shape": json_values}) | json_values,
    share=9)
env_ids = (st.integers(-1, 3) | st.lists(json_scalars, max_size=2)  # a JSON list or object is not hashable
           | st.dictionaries(st.text(max_size=2), json_scalars, max_size=2) | json_values)
headers = st.builds(lambda fields, arrays, extra: {**extra, **fields, **arrays}, st.fixed_dictionaries({}, optional={
    "op": mostly(st.sampled_from(("make", "reset", "step", "render", "close")), json_values, share=7),
    "env": env_ids, "seed": json_values, "env_id": st.text(max_size=20) | json_values, "kwargs": json_values,
}), mostly(st.fixed_dictionaries({"arrays": mostly(st.lists(descriptions, min_size=1, max_size=3), json_values)}),
           st.just({}), share=6),
    st.dictionaries(st.text(max_size=4), json_values, max_size=2)).filter(lambda header: not spawns(header))


def declared_size(item: Any) -> int | None:
    """Bytes of the array an ``arrays`` entry describes, where the description is a valid one."""
    if not (isinstance(item, dict) and item.get("dtype") in protocol.ARRAY_DTYPES
            and isinstance(item.get("shape"), list)
            and all(type(n) is int and 0 <= n <= 1 << 24 for n in item["shape"])):
        return None
    return math.prod(item["shape"]) * np.dtype(item["dtype"]).itemsize


@st.composite
def frames(draw: st.DrawFn) -> bytes:
    """A frame as a client might send it: a header (JSON, or not), arrays' bytes, the two length
    fields and the magic, each mostly right and sometimes wrong, and maybe cut short."""
    header = draw(headers)
    head = draw(mostly(st.just(json.dumps(header).encode()), st.one_of(
        st.integers(0, 120).map(lambda n: json.dumps(header).encode()[:n]),  # truncated JSON
        json_values.map(lambda value: json.dumps(value).encode()),  # JSON, mostly not an object
        st.binary(max_size=40),
        st.binary(max_size=20).map(lambda raw: b"\xff\xfe" + raw),  # not UTF-8
        (st.integers(1, 2000) | st.just(100_000)).map(lambda n: b"[" * n + b"]" * n),  # recursion limit: ~1000
        st.integers(4250, 4350).map(lambda n: b'{"seed": ' + b"7" * n + b"}"),  # Python reads 4300 digits at most
        st.sampled_from([b'{"seed": NaN}', b'{"op": Infinity, "env": -Infinity}', b'{"op": "step", "op": "reset"}']),
    ), share=6))
    payload = b""
    if isinstance(header.get("arrays"), list):
        for item in header["arrays"]:
            size = declared_size(item)
            if size is not None and size <= 4096:
                payload += draw(st.sampled_from([b"\x00", b"\x01", b"\xff"])) * size
    cut = draw(mostly(st.just(0), st.sampled_from([-1, 1, -8, 8]), share=5))  # arrays' bytes exact, short or long
    payload = payload[:len(payload) + cut] if cut < 0 else payload + b"\x07" * cut
    head_length = draw(mostly(st.just(len(head)), st.integers(0, len(head) + 8) | st.integers(0, (1 << 32) - 1)))
    body = struct.pack(">I", head_length) + head + payload
    length = draw(mostly(st.just(len(body)), st.integers(0, len(body) + 8) | st.sampled_from(
        [0, 3, protocol.MAX_FRAME_BYTES, protocol.MAX_FRAME_BYTES + 1, (1 << 32) - 1])))
    magic = draw(mostly(st.just(protocol.MAGIC), st.binary(min_size=4, max_size=4), share=9))
    frame = struct.pack(">4sI", magic, length) + body
    if draw(st.integers(0, 9)) == 9:
        frame = frame[:draw(st.integers(0, len(frame)))]
    return frame


def raw_frame(head: bytes, payload: bytes = b"", length: int | None = None) -> bytes:
    body = struct.pack(">I", len(head)) + head + payload
    return struct.pack(">4sI", protocol.MAGIC, len(body) if length is None else length) + body


def described(shape: list[int], dtype: str = "float64", op: str = "step") -> bytes:
    return json.dumps({"op": op, "arrays": [{"name": "action", "dtype": dtype, "shape": shape}]}).encode()


# the frames that broke the decoder or the server before they were fixed (what escaped, and from
# where, in the comments; now each gets a ProtocolError or UnknownEnvironment reply), and classics
DEEP = raw_frame(b"[" * 100_000 + b"]" * 100_000)  # RecursionError escaped json.loads
BIG_INT = raw_frame(b'{"op": "reset", "seed": ' + b"1" * 5000 + b"}")  # ValueError: more than 4300 digits
DIMENSIONS_65 = raw_frame(described([1] * 65, "uint8"), b"\x00")  # ValueError from numpy's reshape
NO_ELEMENTS_HUGE = raw_frame(described([0] + [1 << 24] * 4))  # ValueError: numpy's "array is too big"
OVERFLOWING = raw_frame(described([1 << 24] * 4))  # an element count past int64
ENV_LIST = raw_frame(b'{"op": "reset", "env": [1]}')  # TypeError (unhashable) escaped the handler
ENV_OBJECT = raw_frame(b'{"op": "step", "env": {}}')
BROKEN_FRAMES = [DEEP, BIG_INT, DIMENSIONS_65, NO_ELEMENTS_HUGE, OVERFLOWING, ENV_LIST, ENV_OBJECT,
                 b"", b"HTTP/1.1 200 OK\r\n\r\n", struct.pack(">4sI", protocol.MAGIC, 3) + b"abc",
                 struct.pack(">4sI", protocol.MAGIC, protocol.MAX_FRAME_BYTES + 1),
                 raw_frame(b'{"op": "reset", "env": 0}')[:-3]]


def with_examples(frames_: list[bytes]):
    def decorate(test):
        for frame in reversed(frames_):
            test = example(frame)(test)
        return test
    return decorate


# ----- the decoder -----

def assert_valid_message(header: Any, arrays: Any, body: bytes) -> None:
    assert isinstance(header, dict) and "arrays" not in header
    assert isinstance(arrays, dict) and all(isinstance(name, str) for name in arrays)
    for array in arrays.values():
        assert isinstance(array, np.ndarray) and array.dtype.name in protocol.ARRAY_DTYPES and array.dtype.isnative
        assert array.ndim <= protocol.MAX_DIMENSIONS
    assert sum(array.nbytes for array in arrays.values()) <= len(body)  # an array is never more than its bytes


@pytest.mark.timeout(300)
@settings(max_examples=DECODER_EXAMPLES, deadline=timedelta(seconds=5), **FUZZ_SETTINGS)
@given(st.one_of(frames(), st.binary(max_size=64)))
@with_examples(BROKEN_FRAMES)
def test_the_decoder_turns_any_bytes_into_a_message_or_a_protocol_error(frame):
    """600 generated frames (``max_examples``; deterministic: ``derandomize=True``) plus the 12
    of BROKEN_FRAMES: arbitrary bytes, and frames wrong in each part (magic, the two lengths;
    JSON that is truncated, not UTF-8, not an object, nested up to 2000 and 100 000 deep, with
    integers of about 4300 digits, Python's limit; array descriptions with wrong dtypes, 31 to 70
    dimensions, shapes like [16777216] * 4 or [0] + [16777216] * 3, and bytes short or left over).
    decode_prefix and decode_body each return a valid message (a dict header; arrays of a
    protocol dtype, in native order, of at most MAX_DIMENSIONS dimensions, no more bytes than
    the body) or raise ProtocolError with a reason, never another exception; within 5 s each
    (Hypothesis' deadline) and with at most 64 bytes of memory per byte of the frame, plus 1 MiB
    (tracemalloc's peak, numpy's buffers included)."""
    tracemalloc.start()
    try:
        try:
            length = protocol.decode_prefix(frame[:protocol.PREFIX.size].ljust(protocol.PREFIX.size, b"\x00"))
            assert protocol.HEADER_LENGTH.size <= length <= protocol.MAX_FRAME_BYTES
        except protocol.ProtocolError:
            pass
        body = frame[protocol.PREFIX.size:]
        try:
            header, arrays = protocol.decode_body(body)
        except protocol.ProtocolError as error:
            assert str(error)  # a reason, for the error reply
            event(f"ProtocolError: {re.sub(r'[0-9]+', 'N', str(error))[:32]}")  # see --hypothesis-show-statistics
        else:
            assert_valid_message(header, arrays, body)
            event("decoded")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak <= 64 * len(frame) + (1 << 20), f"decoding {len(frame)} bytes took {peak} bytes of memory"


valid_arrays = st.dictionaries(
    st.text(max_size=6),
    st.sampled_from(protocol.ARRAY_DTYPES).flatmap(
        lambda dtype: hnp.arrays(dtype, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4))),
    max_size=3)
valid_headers = st.dictionaries(st.text(max_size=6).filter(lambda key: key != "arrays"), json_values, max_size=4)


@pytest.mark.timeout(300)
@settings(max_examples=ROUND_TRIP_EXAMPLES, deadline=timedelta(seconds=5), **FUZZ_SETTINGS)
@given(valid_headers, valid_arrays)
def test_the_decoder_returns_every_message_the_encoder_wrote(header, arrays):
    """200 generated messages (``max_examples``; ``derandomize=True``): a JSON header and up to three
    arrays of every protocol dtype, 0 to 3 dimensions, empty ones included. encode then
    decode_prefix and decode_body give back the header and every array, dtype, shape and bits
    (NaN included), so that "decodes to a valid message" above means the message sent."""
    frame = protocol.encode(header, arrays)
    length = protocol.decode_prefix(frame[:protocol.PREFIX.size])
    assert length == len(frame) - protocol.PREFIX.size
    got_header, got_arrays = protocol.decode_body(frame[protocol.PREFIX.size:])
    assert got_header == header and list(got_arrays) == list(arrays)
    for name, array in arrays.items():
        assert got_arrays[name].dtype == array.dtype and got_arrays[name].shape == array.shape
        assert got_arrays[name].tobytes() == array.tobytes()


# ----- the server -----

class ServerUnderTest:
    """``python -m reacher.server`` on a free loopback port, its stderr kept in a file."""

    def __init__(self, stderr_path: Path) -> None:
        self.stderr_path = stderr_path
        with open(stderr_path, "w") as stderr:
            self.process = subprocess.Popen([sys.executable, "-m", "reacher.server", "--host", "127.0.0.1",
                                             "--port", "0", "--idle-timeout", "60"],
                                            stdout=subprocess.PIPE, stderr=stderr, text=True)
        line = self.process.stdout.readline()  # "simulation server listening on HOST:PORT"
        if "listening on" not in line:
            self.stop()
            raise RuntimeError(f"the server did not start: {line!r}; stderr: {self.stderr()}")
        host, port = line.rsplit(" ", 1)[1].strip().rsplit(":", 1)
        self.address = (host, int(port))

    def stderr(self) -> str:
        return self.stderr_path.read_text()

    def stop(self) -> None:
        self.process.terminate()
        try:
            self.process.wait(10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        self.process.stdout.close()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """The server, once for the module. conftest's no_orphans, a per-test check, would find it
    alive; instead, what it started (environment workers) must end with it."""
    running = ServerUnderTest(tmp_path_factory.mktemp("fuzzed_server") / "stderr.txt")
    yield running
    children = psutil.Process(running.process.pid).children(recursive=True)
    running.stop()
    _, alive = psutil.wait_procs(children, timeout=10)
    assert not alive, f"processes of the server alive after it stopped: {[p.cmdline() for p in alive]}"


class SteppingClient:
    """A well-behaved client in a thread of its own: RemoteEnv and a local environment of the same
    seed stepped with the same random actions, every transition compared, until stopped."""

    def __init__(self, address: tuple[str, int]) -> None:
        self.remote = reacher.RemoteEnv(*address, PLANAR, max_episode_steps=50)
        self.local = gym.make(PLANAR, max_episode_steps=50)
        self.rng = np.random.default_rng(0)
        self.steps, self.failures = 0, []
        self.space = self.remote.observation_space
        remote, local = self.remote.reset(seed=3)[0], self.local.reset(seed=3)[0]
        np.testing.assert_array_equal(remote, local)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def step(self) -> None:
        action = self.rng.uniform(-1, 1, 2)
        got, want = self.remote.step(action), self.local.step(action)
        assert self.space.contains(got[0]) and got[0].dtype == want[0].dtype
        np.testing.assert_array_equal(got[0], want[0])
        assert got[1:] == want[1:], (got[1:], want[1:])
        if want[2] or want[3]:
            np.testing.assert_array_equal(self.remote.reset()[0], self.local.reset()[0])
        self.steps += 1

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.step()
            except Exception as error:  # noqa: BLE001  (reported by the test)
                self.failures.append(repr(error))
                return
            time.sleep(0.005)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(30)
        assert not self._thread.is_alive(), "the stepping client hangs"


def exchange(address: tuple[str, int], data: bytes) -> list[dict]:
    """Send ``data`` on a fresh connection and end the sending side; the replies' headers, read
    until the server closes. Fails the test if it neither replies nor closes within REPLY_TIMEOUT."""
    received = b""
    with socket.create_connection(address, timeout=REPLY_TIMEOUT) as sock:
        try:
            sock.sendall(data)
            sock.shutdown(socket.SHUT_WR)
        except (BrokenPipeError, ConnectionResetError):
            pass  # the server refused the frame and closed before all of it was sent
        deadline = time.monotonic() + REPLY_TIMEOUT
        while True:
            sock.settimeout(max(0.01, deadline - time.monotonic()))
            try:
                chunk = sock.recv(1 << 16)
            except ConnectionResetError:
                break  # closed with bytes of ours unread: a reset, after the replies
            except TimeoutError:
                pytest.fail(f"no reply and no close within {REPLY_TIMEOUT} s for frame {data[:80]!r}... "
                            f"({len(data)} bytes); received {received[:200]!r}")
            if not chunk:
                break
            received += chunk
    replies = []
    while received:
        length = protocol.decode_prefix(received[:protocol.PREFIX.size], max_bytes=1 << 24)
        assert len(received) >= protocol.PREFIX.size + length, f"a reply cut short: {received[:200]!r}"
        header, _ = protocol.decode_body(received[protocol.PREFIX.size:protocol.PREFIX.size + length])
        replies.append(header)
        received = received[protocol.PREFIX.size + length:]
    return replies


def expected_replies(data: bytes) -> list[str]:
    """What the server's docstring promises for a stream: frame by frame, "ProtocolError" (then
    the connection ends) for an undecodable one, "reply" for a decodable one; nothing for the
    incomplete frame at the end, whose connection closes when the client stops sending. The
    prefix is judged by the documented rules, independently of protocol.decode_prefix."""
    promised = []
    while len(data) >= protocol.PREFIX.size:
        magic, length = struct.unpack(">4sI", data[:protocol.PREFIX.size])
        if magic != b"RCH1" or length > protocol.MAX_FRAME_BYTES or length < 4:
            return promised + ["ProtocolError"]
        if len(data) < protocol.PREFIX.size + length:
            break  # the body never comes
        try:
            protocol.decode_body(data[protocol.PREFIX.size:protocol.PREFIX.size + length])
        except protocol.ProtocolError:
            return promised + ["ProtocolError"]
        promised.append("reply")
        data = data[protocol.PREFIX.size + length:]
    return promised


def fuzz_server(server: ServerUnderTest) -> None:
    @settings(max_examples=SERVER_EXAMPLES, deadline=None, **FUZZ_SETTINGS)
    @given(st.one_of(frames(), st.binary(max_size=64)))
    @with_examples(BROKEN_FRAMES)
    def every_frame_gets_a_reply_or_a_clean_close(frame):
        replies = exchange(server.address, frame)
        promised = expected_replies(frame)
        assert len(replies) == len(promised), (frame[:200], replies, promised)
        event(f"replies {[reply['error'] for reply in replies]}")
        for reply, kind in zip(replies, promised):
            assert reply["ok"] is False and isinstance(reply["error"], str) and isinstance(reply["message"], str), reply
            assert reply["message"]  # a reason
            assert (reply["error"] == "ProtocolError") == (kind == "ProtocolError"), (frame[:200], reply, kind)

    every_frame_gets_a_reply_or_a_clean_close()


@pytest.mark.timeout(300)
def test_the_server_answers_every_fuzzed_frame_while_another_client_keeps_stepping(server):
    """250 generated frames (``max_examples``; deterministic: ``derandomize=True``, no deadline:
    each exchange has its own REPLY_TIMEOUT of 5 s) plus the 12 of BROKEN_FRAMES, each sent on a
    fresh connection to a running ``python -m reacher.server``, which then stops sending. Each
    complete frame gets exactly one well-formed error reply with a reason (kind ProtocolError for
    an undecodable frame, after which the server closes; another kind for a decodable one), a
    frame cut short gets a clean close, and all within 5 s. Meanwhile a RemoteEnv steps
    throughout, every transition equal to a local run of the same seed; afterwards it still
    steps, the server process is alive and its stderr holds no traceback (no exception escaped
    to asyncio)."""
    client = SteppingClient(server.address)
    try:
        started = client.steps
        fuzz_server(server)
        during = client.steps - started
        client.stop()
        assert client.failures == [], client.failures
        assert during >= 10, f"the well-behaved client stepped only {during} times during the fuzzing"
        for _ in range(20):
            client.step()
    finally:
        client.stop()
        client.remote.close()
    assert server.process.poll() is None, f"the server exited with {server.process.returncode}: {server.stderr()}"
    stderr = server.stderr()
    assert "Traceback" not in stderr and "Unhandled exception" not in stderr, stderr
    # and a new client is served as the first one was
    env = reacher.RemoteEnv(*server.address, PLANAR)
    try:
        np.testing.assert_array_equal(env.reset(seed=9)[0], gym.make(PLANAR).reset(seed=9)[0])
    finally:
        env.close()
