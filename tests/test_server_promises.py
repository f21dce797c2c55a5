"""The promises of reacher/simulation/server.py's docstring, each asserted exactly over a real TCP socket on loopback.

A crashing environment takes nobody else down; every documented limit admits requests up to it
and refuses the next one; several environments share one connection; a step's every part
(observation, reward, flags, info) and ``render`` cross the wire unchanged; a bad seed is an
error reply; many clients at once for a thousand steps each get a local run's every number.
(tests/test_server.py holds the protocol's error replies and the disconnecting client.)
"""

from __future__ import annotations

import os
import select
import signal
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import psutil
import pytest

import reacher
from reacher.simulation import protocol
from reacher.simulation.remote import RemoteError
from reacher.simulation.server import ServerLimits, SimulationServer

pytestmark = pytest.mark.usefixtures("no_orphans")
PLANAR, DART = "reacher/PlanarReacher-v0", "reacher/DartReacher-v0"
Transition = tuple[Any, float, bool, bool, dict]


def connect(server: SimulationServer) -> socket.socket:
    return socket.create_connection(server.address, timeout=30)


def request(sock: socket.socket, header: dict, arrays: dict | None = None) -> tuple[dict, dict]:
    sock.sendall(protocol.encode(header, arrays))
    return protocol.receive_frame(sock, max_bytes=1 << 24)


def make(sock: socket.socket, env_id: str = PLANAR, **kwargs: Any) -> int:
    """A new environment on this connection (its id); fails the test on an error reply."""
    reply, _ = request(sock, {"op": "make", "env_id": env_id, "kwargs": kwargs})
    assert reply["ok"], reply
    return reply["env"]


def remote_reset(sock: socket.socket, env: int, seed: int | None) -> Any:
    reply, arrays = request(sock, {"op": "reset", "env": env, "seed": seed})
    assert reply["ok"], reply
    return protocol.observation_from_arrays(arrays)


def remote_step(sock: socket.socket, env: int, action: np.ndarray) -> Transition:
    reply, arrays = request(sock, {"op": "step", "env": env}, {"action": np.asarray(action, np.float64)})
    assert reply["ok"], reply
    return (protocol.observation_from_arrays(arrays), reply["reward"], reply["terminated"], reply["truncated"],
            reply["info"])


def is_closed(sock: socket.socket, wait: float = 10.0) -> bool:
    """Whether the peer closes ``sock`` within ``wait`` seconds (nothing else may arrive)."""
    sock.settimeout(wait)
    try:
        return sock.recv(1) == b""
    except ConnectionResetError:
        return True
    except TimeoutError:
        return False


def assert_same_observation(got: Any, want: Any) -> None:
    if isinstance(want, dict):
        assert set(got) == set(want)
        for key in want:
            assert got[key].dtype == want[key].dtype
            np.testing.assert_array_equal(got[key], want[key])
    else:
        assert got.dtype == want.dtype
        np.testing.assert_array_equal(got, want)


def assert_same_transition(got: Transition, want: Transition) -> None:
    """Observation bit for bit, reward to the last bit, both flags and the info dict equal."""
    assert_same_observation(got[0], want[0])
    assert type(got[1]) is float and got[1] == want[1], (got[1], want[1])
    assert (got[2], got[3]) == (want[2], want[3])
    assert got[4] == want[4]


def spinning_actions(steps: int, seed: int, action: tuple[float, float]) -> np.ndarray:
    """Random actions, every other block of 50 replaced by ``action`` (a spin that reaches targets)."""
    actions = np.random.default_rng(seed).uniform(-1, 1, size=(steps, 2))
    for start in range(0, steps, 100):
        actions[start:start + 50] = action
    return actions


def worker_pids() -> set[int]:
    """Spawned environment processes below this test process."""
    pids = set()
    for child in psutil.Process().children(recursive=True):
        try:
            command = " ".join(child.cmdline())
        except psutil.NoSuchProcess:
            continue
        if "spawn_main" in command and "resource_tracker" not in command:
            pids.add(child.pid)
    return pids


def is_dead(pid: int) -> bool:
    """Whether process ``pid`` has ended (gone, or a zombie waiting for its parent)."""
    try:
        return psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


def wait_for(condition: Callable[[], bool], seconds: float = 10.0) -> bool:
    """Whether ``condition`` holds within ``seconds`` (polled)."""
    deadline = time.monotonic() + seconds
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.02)
    return condition()


class LockstepPair:
    """One environment stepped on the server and locally with the same seed and actions."""

    def __init__(self, remote: gym.Env, local: gym.Env, seed: int) -> None:
        self.remote, self.local = remote, local
        assert_same_observation(remote.reset(seed=seed)[0], local.reset(seed=seed)[0])
        self.episodes = {"terminated": 0, "truncated": 0}

    def step(self, action: np.ndarray) -> None:
        got, want = self.remote.step(action), self.local.step(action)
        assert_same_transition(got, want)
        if want[2] or want[3]:
            self.episodes["terminated" if want[2] else "truncated"] += 1
            assert_same_observation(self.remote.reset()[0], self.local.reset()[0])


def test_a_killed_environment_fails_its_own_client_only():
    """SIGKILL one client's environment mid-episode: that client gets a WorkerDied reply naming the
    dead process, and its connection goes on; every other client's run stays a local run's."""
    with SimulationServer() as server:
        victim = connect(server)
        before = worker_pids()
        victim_env = make(victim)
        (victim_pid,) = worker_pids() - before
        others = [LockstepPair(reacher.RemoteEnv(*server.address, env_id, max_episode_steps=40),
                               gym.make(env_id, max_episode_steps=40), seed)
                  for env_id, seed in ((PLANAR, 1), (PLANAR, 2), (DART, 3))]
        remote_reset(victim, victim_env, 0)
        actions = spinning_actions(160, 0, (1.0, 0.4))
        for action in actions[:60]:
            remote_step(victim, victim_env, action)
            for pair in others:
                pair.step(action)
        assert server.environments == 4
        os.kill(victim_pid, signal.SIGKILL)
        assert wait_for(lambda: is_dead(victim_pid))
        reply, _ = request(victim, {"op": "step", "env": victim_env}, {"action": np.zeros(2)})
        assert reply["ok"] is False and reply["error"] == "WorkerDied"
        assert f"worker process {victim_pid} " in reply["message"] and "died" in reply["message"]
        assert server.environments == 3  # the dead one is no longer counted
        reply, _ = request(victim, {"op": "reset", "env": victim_env, "seed": 0})
        assert reply["error"] == "UnknownEnvironment"  # and no longer addressable
        for action in actions[60:]:
            for pair in others:
                pair.step(action)
        assert sum(pair.episodes["truncated"] + pair.episodes["terminated"] for pair in others) >= 6
        # the victim's connection is served as before
        fresh = make(victim)
        local = gym.make(PLANAR)
        assert_same_observation(remote_reset(victim, fresh, 5), local.reset(seed=5)[0])
        for action in actions[:20]:
            assert_same_transition(remote_step(victim, fresh, action), local.step(action))
        for pair in others:
            pair.remote.close()
        victim.close()


def test_a_worker_killed_while_it_computes_a_step_gets_a_worker_died_reply():
    """The worker dies with the step request in its pipe (stopped by SIGSTOP so that it cannot
    answer, then killed): the server, waiting for the reply, answers WorkerDied within seconds."""
    with SimulationServer() as server:
        sock = connect(server)
        before = worker_pids()
        env = make(sock)
        (pid,) = worker_pids() - before
        remote_reset(sock, env, 0)
        os.kill(pid, signal.SIGSTOP)
        sock.sendall(protocol.encode({"op": "step", "env": env}, {"action": np.zeros(2)}))
        time.sleep(0.5)  # the server has passed the step on and waits for the reply
        os.kill(pid, signal.SIGKILL)
        killed = time.monotonic()
        reply, _ = protocol.receive_frame(sock)
        assert reply["ok"] is False and reply["error"] == "WorkerDied" and f"worker process {pid} " in reply["message"]
        assert time.monotonic() - killed < 5
        assert server.environments == 0
        sock.close()


def test_remote_env_raises_worker_died_naming_the_process():
    """RemoteEnv turns the WorkerDied reply into a RemoteError of that kind, with the pid."""
    with SimulationServer() as server:
        before = worker_pids()
        env = reacher.RemoteEnv(*server.address, DART)
        (pid,) = worker_pids() - before
        env.reset(seed=0)
        env.step(np.zeros(2))
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(RemoteError, match=f"WorkerDied: the worker process {pid} of {DART} died") as caught:
            env.step(np.zeros(2))
        assert caught.value.kind == "WorkerDied"
        env.close()


def test_environments_per_connection_up_to_the_limit_and_not_one_more():
    """max_envs_per_connection=3: three makes succeed, the fourth is LimitExceeded; closing one
    frees its place; another connection has places of its own."""
    with SimulationServer(limits=ServerLimits(max_envs_per_connection=3, max_envs=10)) as server:
        sock, other = connect(server), connect(server)
        ids = [make(sock) for _ in range(3)]
        reply, _ = request(sock, {"op": "make", "env_id": PLANAR, "kwargs": {}})
        assert reply["ok"] is False and reply["error"] == "LimitExceeded"
        assert "at most 3 environments per connection" in reply["message"]
        assert server.environments == 3
        make(other)
        reply, _ = request(sock, {"op": "close", "env": ids[0]})
        assert reply["ok"] and server.environments == 3
        make(sock)
        reply, _ = request(sock, {"op": "make", "env_id": PLANAR, "kwargs": {}})
        assert reply["error"] == "LimitExceeded"
        sock.close()
        other.close()
        assert wait_for(lambda: server.environments == 0)


def test_environments_in_all_up_to_the_limit_and_not_one_more():
    """max_envs=3 over two connections of up to 2 each: the third environment in all is made, the
    fourth refused (its connection holds only one); a connection that leaves frees its share."""
    with SimulationServer(limits=ServerLimits(max_envs_per_connection=2, max_envs=3)) as server:
        first, second = connect(server), connect(server)
        make(first), make(first), make(second)
        assert server.environments == 3
        reply, _ = request(second, {"op": "make", "env_id": PLANAR, "kwargs": {}})
        assert reply["ok"] is False and reply["error"] == "LimitExceeded" and "3 in all" in reply["message"]
        first.close()
        assert wait_for(lambda: server.environments == 1)
        make(second)
        assert server.environments == 2
        second.close()


def test_connections_up_to_the_limit_and_not_one_more():
    """max_connections=3: three connections are served, the fourth gets LimitExceeded and is
    closed; once one of the three has left, a new one is served."""
    with SimulationServer(limits=ServerLimits(max_connections=3)) as server:
        def served(sock: socket.socket) -> dict:
            return request(sock, {"op": "reset", "env": 0, "seed": 0})[0]

        accepted = [connect(server) for _ in range(3)]
        assert [served(sock)["error"] for sock in accepted] == ["UnknownEnvironment"] * 3
        refused = connect(server)
        reply, _ = protocol.receive_frame(refused)
        assert (reply["ok"] is False and reply["error"] == "LimitExceeded"
                and "at most 3 connections" in reply["message"])
        assert is_closed(refused)
        assert served(accepted[2])["error"] == "UnknownEnvironment"  # the refusal did not take a place
        accepted.pop(0).close()

        def new_one_is_served() -> bool:
            with connect(server) as sock:
                return served(sock)["error"] == "UnknownEnvironment"

        assert wait_for(new_one_is_served)
        for sock in accepted:
            sock.close()


def frame_with_body(size: int) -> bytes:
    """A request frame (an unknown op, padded) whose body is exactly ``size`` bytes."""
    empty = len(protocol.encode({"op": "fly", "padding": ""})) - protocol.PREFIX.size
    frame = protocol.encode({"op": "fly", "padding": "x" * (size - empty)})
    assert len(frame) == protocol.PREFIX.size + size
    return frame


def test_frames_up_to_the_frame_limit_are_read_and_one_byte_more_is_refused():
    """max_frame_bytes=2048: a body of 2048 bytes is decoded and answered, the connection goes on;
    a body of 2049 is refused before it is read and the connection closed."""
    with SimulationServer(limits=ServerLimits(max_frame_bytes=2048)) as server:
        sock = connect(server)
        for _ in range(2):
            sock.sendall(frame_with_body(2048))
            reply, _ = protocol.receive_frame(sock)
            assert reply["ok"] is False and reply["error"] == "UnknownOperation"
        sock.sendall(frame_with_body(2049))
        reply, _ = protocol.receive_frame(sock)
        assert reply["error"] == "ProtocolError"
        assert "frame of 2049 bytes is larger than the limit of 2048 bytes" in reply["message"]
        assert is_closed(sock)
        sock.close()


def test_idle_timeout_closes_a_silent_connection_and_not_before():
    """idle_timeout=1: a request after 0.5 s of silence is served; then silence closes the
    connection one timeout after the last reply (not earlier)."""
    with SimulationServer(limits=ServerLimits(idle_timeout=1.0)) as server:
        sock = connect(server)
        time.sleep(0.5)
        reply, _ = request(sock, {"op": "reset", "env": 0})
        assert reply["error"] == "UnknownEnvironment"
        replied = time.monotonic()
        assert is_closed(sock)
        assert 0.95 <= time.monotonic() - replied < 3.0
        sock.close()


def test_idle_timeout_bounds_a_trickling_frame():
    """idle_timeout=1 bounds the delivery of one frame: a frame sent a byte every 0.1 s (never
    silent for long) is cut before it is complete, between 1 and 3 s after its first byte."""
    with SimulationServer(limits=ServerLimits(idle_timeout=1.0)) as server:
        sock = connect(server)
        frame = protocol.encode({"op": "reset", "env": 0, "padding": "x" * 40})
        started, sent = time.monotonic(), 0
        while sent < len(frame):
            if select.select([sock], [], [], 0)[0]:
                break  # the server closed the connection (EOF is readable)
            try:
                sock.sendall(frame[sent:sent + 1])
            except (BrokenPipeError, ConnectionResetError):
                break
            sent += 1
            time.sleep(0.1)
        cut = time.monotonic() - started
        assert sent < len(frame) and is_closed(sock)
        assert 1.0 <= cut < 3.0, cut
        sock.close()


def test_several_environments_on_one_connection_each_follow_their_own_seed():
    """Three environments (two planar, one Dart) made on one connection and stepped in turn: each
    transition equals that of a local environment of its own seed and options."""
    specs = [(PLANAR, {"max_episode_steps": 50}, 11), (PLANAR, {"observation": "both", "background_noise": True}, 12),
             (DART, {"max_episode_steps": 50}, 13)]
    with SimulationServer() as server:
        sock = connect(server)
        envs = [make(sock, env_id, **kwargs) for env_id, kwargs, _ in specs]
        assert len(set(envs)) == 3 and server.environments == 3
        locals_ = [gym.make(env_id, **kwargs) for env_id, kwargs, _ in specs]
        for env, local, (_, _, seed) in zip(envs, locals_, specs):
            assert_same_observation(remote_reset(sock, env, seed), local.reset(seed=seed)[0])
        actions = spinning_actions(120, 1, (1.0, 0.4))
        episodes = 0
        for _step, action in enumerate(actions):
            for env, local in zip(envs, locals_):
                want = local.step(action)
                assert_same_transition(remote_step(sock, env, action), want)
                if want[2] or want[3]:
                    episodes += 1
                    assert_same_observation(remote_reset(sock, env, None), local.reset()[0])
        assert episodes >= 4  # the 50-step limits and the spin ended episodes in between
        sock.close()


@pytest.mark.parametrize("env_id, spin, steps", [(PLANAR, (1.0, 0.4), 600), (DART, (0.1, 0.3), 600)])
def test_rewards_flags_and_info_over_the_wire_equal_a_local_run(env_id, spin, steps):
    """RemoteEnv against the local environment, step by step: observation, reward, terminated,
    truncated and info all equal, over episodes that end both ways (success and the step limit)."""
    with SimulationServer() as server:
        pair = LockstepPair(reacher.RemoteEnv(*server.address, env_id, max_episode_steps=100),
                            gym.make(env_id, max_episode_steps=100), seed=21)
        for action in np.tile(np.asarray(spin), (steps, 1)) + np.random.default_rng(2).normal(0, 0.01, (steps, 2)):
            pair.step(action)
        assert pair.episodes["terminated"] >= 1 and pair.episodes["truncated"] >= 1, pair.episodes
        pair.remote.close()


@pytest.mark.parametrize("env_id, kwargs, shape", [(PLANAR, {"render_size": 96}, (96, 96, 3)),
                                                   (DART, {"render_size": 80}, (80, 80, 3))])
def test_render_over_the_wire_is_the_local_frame(env_id, kwargs, shape):
    """render() of a RemoteEnv made with render_mode='rgb_array' is the local environment's frame,
    bit for bit, after the same steps; without a render mode it is None, as locally."""
    with SimulationServer() as server:
        remote = reacher.RemoteEnv(*server.address, env_id, render_mode="rgb_array", **kwargs)
        local = gym.make(env_id, render_mode="rgb_array", **kwargs)
        assert remote.render_mode == "rgb_array"
        remote.reset(seed=4)
        local.reset(seed=4)
        frames = []
        for action in ((0.0, 0.0), (1.0, -0.5), (1.0, -0.5)):
            remote.step(np.array(action))
            local.step(np.array(action))
            got, want = remote.render(), local.render()
            assert got.shape == shape and got.dtype == np.uint8
            np.testing.assert_array_equal(got, want)
            frames.append(got)
        assert not np.array_equal(frames[0], frames[2])  # the frames follow the arm
        remote.close()
        plain = reacher.RemoteEnv(*server.address, env_id)
        plain.reset(seed=4)
        assert plain.render() is None and plain.render_mode is None
        plain.close()


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True, [1]])
def test_a_bad_seed_gets_an_error_reply_and_the_connection_goes_on(seed):
    """reset with a seed that is not a non-negative int (nor null): a ValueError reply naming it;
    the environment then resets with a good seed as a local one does."""
    with SimulationServer() as server:
        sock = connect(server)
        env = make(sock)
        reply, _ = request(sock, {"op": "reset", "env": env, "seed": seed})
        assert reply["ok"] is False and reply["error"] == "ValueError" and f"seed={seed!r}" in reply["message"]
        assert_same_observation(remote_reset(sock, env, 3), gym.make(PLANAR).reset(seed=3)[0])
        sock.close()


LOAD_CLIENTS, LOAD_STEPS = 6, 1000


def test_many_clients_at_once_every_step_equals_a_local_run():
    """The short load test (bench/bench_server_load.py is the long one): 6 clients in threads,
    1000 steps each, every transition compared with a local environment of the same seed; no
    mismatch, every step done, all within 60 s."""
    mismatches, steps_done, failures = [0] * LOAD_CLIENTS, [0] * LOAD_CLIENTS, []

    def client(index: int) -> None:
        try:
            remote = reacher.RemoteEnv(*server.address, PLANAR, max_episode_steps=100)
            local = gym.make(PLANAR, max_episode_steps=100)
            seed = 1000 + index
            remote.reset(seed=seed)
            local.reset(seed=seed)
            for action in spinning_actions(LOAD_STEPS, seed, (1.0, 0.4)):
                got, want = remote.step(action), local.step(action)
                try:
                    assert_same_transition(got, want)
                except AssertionError:
                    mismatches[index] += 1
                if want[2] or want[3]:
                    if not np.array_equal(remote.reset()[0], local.reset()[0]):
                        mismatches[index] += 1
                steps_done[index] += 1
            remote.close()
        except Exception as error:  # noqa: BLE001  (reported by the test below)
            failures.append(f"client {index}: {error!r}")

    with SimulationServer() as server:
        started = time.monotonic()
        threads = [threading.Thread(target=client, args=(i,)) for i in range(LOAD_CLIENTS)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(max(0.0, 60 - (time.monotonic() - started)))
        assert not any(thread.is_alive() for thread in threads), "clients still running after 60 s"
        assert failures == [] and mismatches == [0] * LOAD_CLIENTS
        assert steps_done == [LOAD_STEPS] * LOAD_CLIENTS
        assert wait_for(lambda: server.environments == 0)


def test_stopping_the_server_while_a_client_leaves_ends_all_its_environments():
    """stop() right after a client with four environments disconnects: the server, freeing them,
    must finish before it stops, so that no environment process outlives it."""
    for _ in range(2):
        server = SimulationServer().start()
        before = worker_pids()
        sock = connect(server)
        for _ in range(4):
            make(sock)
        ours = worker_pids() - before
        assert len(ours) == 4
        sock.close()
        time.sleep(0.02)  # the server has seen the disconnection and is freeing the environments
        server.stop()
        assert wait_for(lambda ours=ours: all(is_dead(pid) for pid in ours), seconds=3), \
            f"environment processes alive after stop(): {sorted(pid for pid in ours if not is_dead(pid))}"
