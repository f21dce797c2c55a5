"""The simulation server and RemoteEnv over a real TCP socket on loopback: the protocol's error replies
and faults (tests/test_server_promises.py holds each documented limit, exactly, and the crash isolation)."""

import re
import socket
import struct
import threading
import time

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import reacher
from reacher.simulation import protocol
from reacher.simulation.server import ServerLimits, SimulationServer

pytestmark = pytest.mark.usefixtures("no_orphans")
PLANAR = "reacher/PlanarReacher-v0"


@pytest.fixture(scope="module")
def server():
    # idle_timeout: long enough that a busy machine never idles a connection out mid-test (a second
    # connection waiting 1 s while the first one's environment was made was cut, under load)
    limits = ServerLimits(max_frame_bytes=64 * 1024, max_envs_per_connection=20, max_envs=40, idle_timeout=30.0)
    with SimulationServer(limits=limits) as running:
        yield running


def raw_connection(server) -> socket.socket:
    sock = socket.create_connection(server.address, timeout=10)
    return sock


def request(sock, header, arrays=None):
    sock.sendall(protocol.encode(header, arrays))
    return protocol.receive_frame(sock, max_bytes=1 << 24)


def is_closed(sock) -> bool:
    try:
        return sock.recv(1) == b""
    except ConnectionResetError:
        return True


def rollout(env, seed, actions):
    """Observations of ``env`` reset with ``seed`` and stepped with ``actions`` (resetting as episodes end)."""
    states = [env.reset(seed=seed)[0]]
    for action in actions:
        observation, _, terminated, truncated, _ = env.step(action)
        states.append(observation)
        if terminated or truncated:
            states.append(env.reset()[0])
    return np.array(states)


def local_states(seed, actions, **kwargs):
    return rollout(gym.make(PLANAR, **kwargs), seed, actions)


def remote_states(server, seed, actions, **kwargs):
    env = reacher.RemoteEnv(*server.address, PLANAR, **kwargs)
    try:
        return rollout(env, seed, actions)
    finally:
        env.close()


def test_sixteen_clients_in_parallel_each_get_the_local_trajectory(server):
    actions = np.random.default_rng(1).uniform(-1, 1, size=(16, 200, 2)).astype(np.float32)
    actions[:4] = [1.0, 0.4]  # spinning arms finish episodes: resets go through the server too
    results = [None] * 16

    def client(i):
        results[i] = remote_states(server, 100 + i, actions[i])

    threads = [threading.Thread(target=client, args=(i,)) for i in range(16)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(120)
    for i in range(16):
        np.testing.assert_array_equal(results[i], local_states(100 + i, actions[i]))
    assert server.environments == 0


def test_check_env_passes_through_remote_env(server):
    for observation in ("state", "both"):
        env = reacher.RemoteEnv(*server.address, PLANAR, observation=observation, background_noise=True)
        try:
            check_env(env, skip_render_check=True)
            obs, _ = env.reset(seed=0)
            assert env.observation_space.contains(obs)
        finally:
            env.close()


def test_dart_pixels_and_states_arrive_with_exact_dtype_and_shape(server):
    env = reacher.RemoteEnv(*server.address, "reacher/DartReacher-v0", observation="both")
    local = gym.make("reacher/DartReacher-v0", observation="both")
    try:
        got, _ = env.reset(seed=4)
        want, _ = local.reset(seed=4)
        assert got["pixels"].dtype == np.uint8 and got["pixels"].shape == (64, 64, 3)
        assert got["state"].dtype == np.float32 and got["state"].shape == (4,)
        np.testing.assert_array_equal(got["pixels"], want["pixels"])
        action = np.array([0.3, -0.7], dtype=np.float32)
        np.testing.assert_array_equal(env.step(action)[0]["state"], local.step(action)[0]["state"])
    finally:
        env.close()


@pytest.mark.parametrize("action, message", [
    (np.zeros(3, np.float32), r"shape \(3,\)"),
    (np.array([np.nan, 0.0], np.float32), "NaN"),
    (np.array([1, 0], np.int64), "dtype int64"),
])
def test_malformed_actions_get_an_error_reply_and_the_connection_goes_on(server, action, message):
    sock = raw_connection(server)
    header, _ = request(sock, {"op": "make", "env_id": PLANAR, "kwargs": {}})
    env_id = header["env"]
    request(sock, {"op": "reset", "env": env_id, "seed": 0})
    reply, _ = request(sock, {"op": "step", "env": env_id}, {"action": action})
    assert reply["ok"] is False and reply["error"] == "ValueError" and re.search(message, reply["message"])
    reply, arrays = request(sock, {"op": "step", "env": env_id}, {"action": np.zeros(2, np.float32)})
    assert reply["ok"] and arrays["obs"].shape == (4,)
    sock.close()


def test_remote_env_raises_value_error_for_a_bad_action(server):
    env = reacher.RemoteEnv(*server.address, PLANAR)
    try:
        env.reset(seed=0)
        with pytest.raises(ValueError, match="NaN"):
            env.step(np.array([np.nan, 0.0]))
    finally:
        env.close()


def test_step_before_reset_unknown_op_and_unknown_ids(server):
    sock = raw_connection(server)
    header, _ = request(sock, {"op": "make", "env_id": PLANAR, "kwargs": {}})
    env_id = header["env"]
    reply, _ = request(sock, {"op": "step", "env": env_id}, {"action": np.zeros(2, np.float32)})
    assert not reply["ok"] and "reset" in reply["message"]
    reply, _ = request(sock, {"op": "fly", "env": env_id})
    assert not reply["ok"] and reply["error"] == "UnknownOperation"
    reply, _ = request(sock, {"op": "reset", "env": env_id + 1000})
    assert not reply["ok"] and reply["error"] == "UnknownEnvironment"
    reply, _ = request(sock, {"op": "make", "env_id": "CartPole-v1"})
    assert not reply["ok"] and reply["error"] == "UnknownEnvironmentId"
    reply, _ = request(sock, {"op": "make", "env_id": "reacher/Nope-v0"})
    assert not reply["ok"] and "Nope" in reply["message"]
    reply, _ = request(sock, {"op": "make", "env_id": PLANAR, "kwargs": {"observation": "rgb"}})
    assert not reply["ok"] and reply["error"] == "ValueError" and "rgb" in reply["message"]
    reply, _ = request(sock, {"op": "reset", "env": env_id, "seed": 0})
    assert reply["ok"]
    sock.close()


def test_environments_of_another_connection_are_not_reachable(server):
    first, second = raw_connection(server), raw_connection(server)
    header, _ = request(first, {"op": "make", "env_id": PLANAR, "kwargs": {}})
    reply, _ = request(second, {"op": "reset", "env": header["env"], "seed": 0})
    assert not reply["ok"] and reply["error"] == "UnknownEnvironment"
    first.close()
    second.close()


OVERFLOWING = (b'{"op": "step", "arrays": [{"name": "a", "dtype": "float32", '
               b'"shape": [16777216, 16777216, 16777216, 16777216]}]}')


@pytest.mark.parametrize("frame, message", [
    (b"HTTP/1.1 200 OK\r\n\r\n", "expected b'RCH1'"),
    (struct.pack(">4sI", b"RCH1", 10_000_000), "larger than the limit"),
    (struct.pack(">4sI", b"RCH1", 9) + struct.pack(">I", 5) + b"{oops", "not UTF-8 JSON"),
    (struct.pack(">4sI", b"RCH1", 10) + struct.pack(">I", 2) + b"[]" + b"xxxx", "expected an object"),
    # a declared shape whose element count overflows int64 (numpy's product wrapped to 0: no reply)
    (struct.pack(">4sI", b"RCH1", 4 + len(OVERFLOWING)) + struct.pack(">I", len(OVERFLOWING)) + OVERFLOWING,
     "needs 316912650057057350374175801344 bytes"),
])
def test_undecodable_frames_get_an_error_reply_then_a_closed_connection(server, frame, message):
    sock = raw_connection(server)
    sock.sendall(frame)
    reply, _ = protocol.receive_frame(sock)
    assert reply["ok"] is False and reply["error"] == "ProtocolError" and message in reply["message"]
    assert is_closed(sock)
    sock.close()


def test_client_that_disconnects_mid_episode_frees_its_environment(server):
    before = server.environments
    sock = raw_connection(server)
    header, _ = request(sock, {"op": "make", "env_id": PLANAR, "kwargs": {}})
    request(sock, {"op": "reset", "env": header["env"], "seed": 0})
    request(sock, {"op": "step", "env": header["env"]}, {"action": np.zeros(2, np.float32)})
    assert server.environments == before + 1
    sock.close()
    deadline = time.monotonic() + 10
    while server.environments != before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert server.environments == before


def test_slow_client_is_cut_after_the_idle_timeout():
    with SimulationServer(limits=ServerLimits(idle_timeout=1.0)) as server:
        sock = raw_connection(server)
        sock.sendall(protocol.encode({"op": "make", "env_id": PLANAR})[:6])  # half a prefix, then silence
        start = time.monotonic()
        assert is_closed(sock)
        assert time.monotonic() - start < 5
        sock.close()


def test_remote_env_raises_connection_error_when_the_server_goes_away():
    server = SimulationServer().start()
    env = reacher.RemoteEnv(*server.address, PLANAR)
    env.reset(seed=0)
    server.stop()
    with pytest.raises(ConnectionError, match="went away"):
        env.step(np.zeros(2, np.float32))
    env.close()
    with pytest.raises(ConnectionError, match="cannot reach"):
        reacher.RemoteEnv(*server.address, PLANAR)


def test_after_the_faults_a_new_client_is_served_correctly(server):
    actions = np.random.default_rng(7).uniform(-1, 1, size=(100, 2)).astype(np.float32)
    np.testing.assert_array_equal(remote_states(server, 55, actions), local_states(55, actions))
