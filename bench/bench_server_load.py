"""Load test of the simulation server: many clients at once, every step compared with a local run.

    .venv/bin/python bench/bench_server_load.py [--clients 16] [--steps 5000] [--env planar|dart] [--timeout 900]

Starts ``python -m reacher.server`` in a process of its own, then ``--clients`` client processes
(spawned), each with a ``RemoteEnv`` and a local environment of the same seed, stepped with the
same actions (random, with blocks of a spinning action that reaches targets, and a 100-step
limit, so that episodes end both ways and resets cross the wire). Every transition (observation,
reward, terminated, truncated, info) and every reset observation is compared; the script prints
the mismatches, the steps done, the wall time, the server's throughput and the round-trip time of
a step, and exits with status 1 unless there were no mismatches and every client finished its
steps within ``--timeout`` seconds. tests/test_server_promises.py runs the short form (6 clients
× 1000 steps, in threads).

On the 2-core development machine with an experiment sweep on both cores (load average 5–9),
16 clients × 5000 steps, planar: 80 000 steps (66 successes, 766 truncations), 0 mismatches,
119 s in all (104 s of stepping, 770 steps/s through the server), a step's round trip p50 18 ms,
p99 48 ms, max 117 ms.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time

import numpy as np

ENV_IDS = {"planar": "reacher/PlanarReacher-v0", "dart": "reacher/DartReacher-v0"}
SPINS = {"planar": (1.0, 0.4), "dart": (0.1, 0.3)}


def same_transition(got: tuple, want: tuple) -> bool:
    """Observation bit for bit, reward exactly, both flags and the info dict equal."""
    return (got[0].dtype == want[0].dtype and np.array_equal(got[0], want[0]) and type(got[1]) is float
            and got[1] == want[1] and (got[2], got[3]) == (want[2], want[3]) and got[4] == want[4])


def run_client(address: tuple[str, int], env_name: str, index: int, steps: int) -> dict:
    """One client: ``steps`` steps of a RemoteEnv beside a local environment of the same seed."""
    from reacher.registry import make_env
    from reacher.simulation.remote import RemoteEnv

    env_id, seed = ENV_IDS[env_name], 1000 + index
    remote = RemoteEnv(*address, env_id, max_episode_steps=100)
    local = make_env(env_id, max_episode_steps=100)
    actions = np.random.default_rng(seed).uniform(-1, 1, size=(steps, 2))
    for start in range(0, steps, 100):
        actions[start:start + 50] = SPINS[env_name]
    mismatches, episodes, round_trips = 0, {"terminated": 0, "truncated": 0}, np.empty(steps)
    mismatches += not np.array_equal(remote.reset(seed=seed)[0], local.reset(seed=seed)[0])
    first_step = time.monotonic()
    for step, action in enumerate(actions):
        started = time.perf_counter()
        got = remote.step(action)
        round_trips[step] = time.perf_counter() - started
        want = local.step(action)
        mismatches += not same_transition(got, want)
        if want[2] or want[3]:
            episodes["terminated" if want[2] else "truncated"] += 1
            mismatches += not np.array_equal(remote.reset()[0], local.reset()[0])
    last_step = time.monotonic()
    remote.close()
    return {"client": index, "steps": steps, "mismatches": mismatches, **episodes, "round_trips": round_trips,
            "stepping": (first_step, last_step)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=16)
    parser.add_argument("--steps", type=int, default=5000, help="steps per client")
    parser.add_argument("--env", choices=sorted(ENV_IDS), default="planar")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds for all clients together")
    args = parser.parse_args()

    from reacher.simulation.server import ServerProcess

    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.1f}; "
          f"{args.clients} clients x {args.steps} steps of {ENV_IDS[args.env]}")
    with ServerProcess("127.0.0.1", "--max-envs", str(args.clients), "--max-connections", str(args.clients)) as server:
        context = multiprocessing.get_context("spawn")
        with context.Pool(args.clients) as pool:
            started = time.monotonic()
            pending = pool.starmap_async(run_client,
                                         [(server.address, args.env, i, args.steps) for i in range(args.clients)])
            try:
                results = pending.get(args.timeout)
            except multiprocessing.TimeoutError:
                print(f"FAILED: the clients did not finish within {args.timeout:.0f} s")
                return 1
            wall = time.monotonic() - started
    round_trips = np.concatenate([result["round_trips"] for result in results]) * 1e3
    mismatches = sum(result["mismatches"] for result in results)
    steps = sum(result["steps"] for result in results)
    print(f"steps: {steps} ({sum(r['terminated'] for r in results)} successes, "
          f"{sum(r['truncated'] for r in results)} truncations), mismatches: {mismatches}")
    stepping = max(r["stepping"][1] for r in results) - min(r["stepping"][0] for r in results)
    print(f"wall time: {wall:.1f} s in all, {stepping:.1f} s from the first client's first step to the last one's "
          f"last: {steps / stepping:,.0f} steps/s through the server")
    print("step round trip (ms): " + ", ".join(f"p{q} {np.percentile(round_trips, q):.2f}" for q in (50, 90, 99))
          + f", max {round_trips.max():.1f}")
    ok = mismatches == 0 and steps == args.clients * args.steps
    print("OK" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
