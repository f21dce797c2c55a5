"""Mutation check of the tests: weakened implementations, one at a time, and the tests that catch each.

    .venv/bin/python bench/mutations.py [--only NAME ...] [--list] [--keep]

Each mutation replaces one piece of source (an exact string, found exactly once, else the
mutation is stale and the script stops) in a fresh copy of the working tree in a temporary
folder, then runs its relevant tests there with ``PYTHONPATH=<copy>`` (the copy shadows the
editable install; spawned workers and ``python -m reacher.server`` inherit it), on one
pytest at a time, with pytest-timeout as a guard against a mutation that hangs. A mutation is
caught when its tests fail; the report names the tests that failed. The unmutated copy runs the
same tests first and must pass. Run on demand, not in CI (about 9 minutes on 2 busy cores).

Report of the run at the commit that added this script (2-core machine, both cores busy with an
experiment sweep; every mutation caught):

- planar-normaliser-small: planar reward divided by (l1 + l2)·2° (the shoulder's share only). Caught
  by test_planar_env.py::test_reward_when_the_gripper_moves_along_the_line_to_the_target (2 cases).
- planar-normaliser-large: planar reward divided by 2·reach·2° (a bound that is never reached).
  Caught by test_planar_env.py::test_reward_sign_and_bounds_over_random_transitions;
  test_planar_env.py::test_reward_when_the_gripper_moves_along_the_line_to_the_target (2 cases).
- dart-normaliser: Dart reward divided by the reach (0.21) instead of twice it. Caught by
  test_dart_env.py::test_reward_is_the_formula_for_a_real_step (2 cases).
- dart-success-distance: Dart success within 0.1·reach = 0.021 instead of 0.025. Caught by
  test_dart_env.py::test_success_exactly_below_the_success_distance (2 cases).
- dart-angle-wrap: Dart angles wrapped into (-1, 1] by arctan2 instead of [-1, 1). Caught by
  test_dart_env.py::test_observed_angles_are_wrapped_into_minus_one_to_one[angles1-expected1].
- ddpg-truncation-terminal: the DDPG baseline stores the step limit as terminal (no bootstrap
  there). Caught by
  test_parallel_ddpg.py::test_the_baseline_bootstraps_at_truncation_and_not_at_a_terminal_state.
- server-envs-per-connection: one environment more per connection than the limit. Caught by
  test_server_promises.py::test_environments_per_connection_up_to_the_limit_and_not_one_more.
- server-envs-in-all: one environment more in all than the limit. Caught by
  test_server_promises.py::test_environments_in_all_up_to_the_limit_and_not_one_more.
- server-connections: one connection fewer than the limit. Caught by
  test_server_promises.py::test_connections_up_to_the_limit_and_not_one_more.
- protocol-frame-size: a frame of exactly the limit refused. Caught by
  test_server_promises.py::test_frames_up_to_the_frame_limit_are_read_and_one_byte_more_is_refused.
- server-keeps-dead-worker: the server reports a dead worker but keeps it, counted, in the
  connection's table. Caught by
  test_server_promises.py::test_a_killed_environment_fails_its_own_client_only;
  test_server_promises.py::test_a_worker_killed_while_it_computes_a_step_gets_a_worker_died_reply.
- server-generic-worker-death: the server lets a dead worker through as an anonymous error. Caught
  by test_server_promises.py::test_a_killed_environment_fails_its_own_client_only;
  test_server_promises.py::test_a_worker_killed_while_it_computes_a_step_gets_a_worker_died_reply;
  test_server_promises.py::test_remote_env_raises_worker_died_naming_the_process.
- async-env-swallows-death: AsyncEnvironment answers a dead worker's call with None instead of
  raising. Caught by test_parallel.py::test_killed_worker_raises_within_seconds;
  test_parallel.py::test_worker_that_dies_while_stepping_is_detected;
  test_server_promises.py::test_a_worker_killed_while_it_computes_a_step_gets_a_worker_died_reply;
  test_server_promises.py::test_remote_env_raises_worker_died_naming_the_process.
- server-reward-float32: the server sends the reward rounded to float32. Caught by
  test_server_promises.py::test_a_killed_environment_fails_its_own_client_only;
  test_server_promises.py::test_many_clients_at_once_every_step_equals_a_local_run;
  test_server_promises.py::test_rewards_flags_and_info_over_the_wire_equal_a_local_run (2 cases);
  test_server_promises.py::test_several_environments_on_one_connection_each_follow_their_own_seed.
- server-stop-race: a leaving connection's handler is forgotten by stop() before its environments
  are freed. Caught by
  test_server_promises.py::test_stopping_the_server_while_a_client_leaves_ends_all_its_environments.

15 of 15 caught; the baseline (unmutated) run passed in 60 s, the whole run took about 9 minutes.

Added later for the experiment records (run with ``--only``, both cores busy with a sweep):

- training-swallows-dead-worker: a parallel training goes on with the workers left when one dies.
  Caught by test_training.py::test_a_dead_worker_is_a_clear_error_and_the_run_resumes_from_its_checkpoint
  (it hung until pytest-timeout stopped it after 300 s).
- record-scores-other-seed: the runner tests a run on other seeds than the ones its record names.
  Caught by test_experiments.py::test_a_records_scores_are_its_actors_on_its_test_seeds (87 s).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PYTHON = ROOT / ".venv" / "bin" / "python"
COPY_IGNORE = shutil.ignore_patterns(".git", ".venv", "results", "figures", "checkpoints", "__pycache__",
                                     "*.egg-info", ".pytest_cache", ".ipynb_checkpoints")
SERVER_TESTS = ("tests/test_server_promises.py", "tests/test_server.py")


@dataclass(frozen=True)
class Mutation:
    """``file``'s ``replacements`` (old, new), each old string found exactly once, and the tests to run."""

    name: str
    description: str
    file: str
    replacements: tuple[tuple[str, str], ...]
    tests: tuple[str, ...]


MUTATIONS: tuple[Mutation, ...] = (
    Mutation("planar-normaliser-small", "planar reward divided by (l1 + l2)·2° (the shoulder's share only)",
             "reacher/envs/kinematics.py",
             (("MAX_DISTANCE_CHANGE: float = (LINK_LENGTHS[0] + 2 * LINK_LENGTHS[1]) * STEP_ANGLE",
               "MAX_DISTANCE_CHANGE: float = (LINK_LENGTHS[0] + LINK_LENGTHS[1]) * STEP_ANGLE"),),
             ("tests/test_planar_env.py",)),
    Mutation("planar-normaliser-large", "planar reward divided by 2·reach·2° (a bound that is never reached)",
             "reacher/envs/kinematics.py",
             (("MAX_DISTANCE_CHANGE: float = (LINK_LENGTHS[0] + 2 * LINK_LENGTHS[1]) * STEP_ANGLE",
               "MAX_DISTANCE_CHANGE: float = 2 * REACH * STEP_ANGLE"),),
             ("tests/test_planar_env.py",)),
    Mutation("dart-normaliser", "Dart reward divided by the reach (0.21) instead of twice it",
             "reacher/envs/dart.py",
             (("MAX_DISTANCE_CHANGE: float = 2 * REACH", "MAX_DISTANCE_CHANGE: float = REACH"),),
             ("tests/test_dart_env.py",)),
    Mutation("dart-success-distance", "Dart success within 0.1·reach = 0.021 instead of 0.025",
             "reacher/envs/dart.py",
             (("SUCCESS_DISTANCE: float = 0.025", "SUCCESS_DISTANCE: float = 0.1 * REACH"),),
             ("tests/test_dart_env.py",)),
    Mutation("dart-angle-wrap", "Dart angles wrapped into (-1, 1] by arctan2 instead of [-1, 1)",
             "reacher/envs/dart.py",
             (("angles = (np.remainder(np.asarray(self.model.arm.getPositions()) + math.pi, 2 * math.pi) - math.pi) "
               "/ math.pi",
               "positions = np.asarray(self.model.arm.getPositions())\n"
               "        angles = np.arctan2(np.sin(positions), np.cos(positions)) / math.pi"),),
             ("tests/test_dart_env.py",)),
    Mutation("ddpg-truncation-terminal", "the DDPG baseline stores the step limit as terminal (no bootstrap there)",
             "reacher/learning/algorithms/ddpg.py",
             (("self.memory.add(state, stored, reward, next_state, terminated)",
               "self.memory.add(state, stored, reward, next_state, terminated or truncated)"),),
             ("tests/test_parallel_ddpg.py::test_the_baseline_bootstraps_at_truncation_and_not_at_a_terminal_state",
              "tests/test_algorithm_parts.py")),
    Mutation("server-envs-per-connection", "one environment more per connection than the limit",
             "reacher/simulation/server.py",
             (("if len(envs) >= self.limits.max_envs_per_connection or",
               "if len(envs) > self.limits.max_envs_per_connection or"),),
             SERVER_TESTS),
    Mutation("server-envs-in-all", "one environment more in all than the limit",
             "reacher/simulation/server.py",
             (("or self._env_count >= self.limits.max_envs:", "or self._env_count > self.limits.max_envs:"),),
             SERVER_TESTS),
    Mutation("server-connections", "one connection fewer than the limit",
             "reacher/simulation/server.py",
             (("if self._connections > self.limits.max_connections:",
               "if self._connections >= self.limits.max_connections:"),),
             SERVER_TESTS),
    Mutation("protocol-frame-size", "a frame of exactly the limit refused",
             "reacher/simulation/protocol.py",
             (("if length > max_bytes:", "if length >= max_bytes:"),),
             SERVER_TESTS),
    Mutation("server-keeps-dead-worker",
             "the server reports a dead worker but keeps it, counted, in the connection's table",
             "reacher/simulation/server.py",
             (("            envs.pop(env_id, None)\n            self._env_count -= 1\n"
               "            raise ClientError(\"WorkerDied\"",
               "            raise ClientError(\"WorkerDied\""),),
             SERVER_TESTS),
    Mutation("server-generic-worker-death", "the server lets a dead worker through as an anonymous error",
             "reacher/simulation/server.py",
             (("        except WorkerDiedError as error:\n            envs.pop(env_id, None)\n"
               "            self._env_count -= 1\n"
               "            raise ClientError(\"WorkerDied\", str(error)) from None\n",
               ""),),
             SERVER_TESTS),
    Mutation("async-env-swallows-death", "AsyncEnvironment answers a dead worker's call with None instead of raising",
             "reacher/simulation/async_environment.py",
             (("                except (EOFError, ConnectionResetError) as error:\n"
               "                    raise self._died() from error",
               "                except (EOFError, ConnectionResetError):\n"
               "                    status, payload = \"ok\", None"),
              ("            if self.process.sentinel in ready or not self.process.is_alive():\n"
               "                raise self._died()",
               "            if self.process.sentinel in ready or not self.process.is_alive():\n"
               "                status, payload = \"ok\", None\n                break")),
             ("tests/test_parallel.py", "tests/test_server_promises.py")),
    Mutation("server-reward-float32", "the server sends the reward rounded to float32",
             "reacher/simulation/server.py",
             (('return ({"ok": True, "reward": float(reward),',
               'return ({"ok": True, "reward": float(np.float32(reward)),'),),
             SERVER_TESTS),
    Mutation("server-stop-race",
             "a leaving connection's handler is forgotten by stop() before its environments are freed",
             "reacher/simulation/server.py",
             (("            for env in envs.values():\n                await self._release(env)\n"
               "            # only now: a stop() that comes while the environments are being freed waits for this\n"
               "            # handler, instead of ending the loop and cancelling it with environments still running\n"
               "            self._handlers.discard(asyncio.current_task())\n",
               "            self._handlers.discard(asyncio.current_task())\n"
               "            for env in envs.values():\n                await self._release(env)\n"),),
             ("tests/test_server_promises.py::test_stopping_the_server_while_a_client_leaves_ends_all_its_environments",)),
    Mutation("training-swallows-dead-worker", "a parallel training goes on with the workers left when one dies",
             "reacher/learning/algorithms/workers.py",
             (("            if failed:\n", "            if False and failed:\n"),),
             ("tests/test_training.py::test_a_dead_worker_is_a_clear_error_and_the_run_resumes_from_its_checkpoint",)),
    Mutation("record-scores-other-seed", "the runner tests a run on other seeds than the ones its record names",
             "reacher/experiments/execution.py",
             (("episodes=config[\"test_episodes\"], seed=evaluation_seed(seed, test),",
               "episodes=config[\"test_episodes\"], seed=evaluation_seed(seed, test) + 1,"),),
             ("tests/test_experiments.py::test_a_records_scores_are_its_actors_on_its_test_seeds",)),
)


def copy_tree(destination: Path) -> Path:
    shutil.copytree(ROOT, destination, ignore=COPY_IGNORE)
    return destination


def apply(mutation: Mutation, tree: Path) -> None:
    path = tree / mutation.file
    source = path.read_text()
    for old, new in mutation.replacements:
        if source.count(old) != 1:
            raise SystemExit(f"stale mutation {mutation.name}: {old!r} occurs {source.count(old)} times in "
                             f"{mutation.file}; update bench/mutations.py")
        source = source.replace(old, new)
    path.write_text(source)


def run_tests(tree: Path, tests: tuple[str, ...], timeout_per_test: int = 180) -> tuple[int, list[str], float]:
    """pytest in ``tree`` on ``tests``: (exit status, the failing tests' ids, seconds)."""
    environment = {**os.environ, "PYTHONPATH": str(tree), "REACHER_OUTPUT": str(tree / "output"),
                   "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONDONTWRITEBYTECODE": "1"}
    command = [str(PYTHON), "-m", "pytest", "-v", "-p", "no:cacheprovider", "-rfE", f"--timeout={timeout_per_test}",
               "--timeout-method=thread", *tests]
    started = time.monotonic()
    try:
        result = subprocess.run(command, cwd=tree, env=environment, capture_output=True, text=True, timeout=1800)
        output, status = result.stdout + result.stderr, result.returncode
    except subprocess.TimeoutExpired as expired:
        output, status = (expired.stdout or "") + "\nTIMEOUT of the whole run\n", -1
    failing = sorted({match.group(2) for match in re.finditer(r"^(FAILED|ERROR) (\S+)", output, re.MULTILINE)})
    if "Timeout" in output and not failing:  # the thread method ends pytest: the hung test is the last one begun
        begun = re.findall(r"^(tests/\S+::\S+)(?: (PASSED|FAILED|ERROR|SKIPPED))?", output, re.MULTILINE)
        unfinished = [test for test, outcome in begun if not outcome]
        failing = [f"{unfinished[-1] if unfinished else 'a test'} (hung: stopped by pytest-timeout)"]
    return status, failing, time.monotonic() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", metavar="NAME", help="run these mutations only")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--keep", action="store_true", help="keep the temporary copies")
    args = parser.parse_args()
    if args.list:
        for mutation in MUTATIONS:
            print(f"{mutation.name:30} {mutation.file:28} {mutation.description}")
        return 0
    chosen = [m for m in MUTATIONS if not args.only or m.name in args.only]
    unknown = set(args.only or ()) - {m.name for m in MUTATIONS}
    if unknown:
        raise SystemExit(f"unknown mutations {sorted(unknown)}; see --list")
    workspace = Path(tempfile.mkdtemp(prefix="reacher-mutations-"))
    try:
        baseline_tests = tuple(dict.fromkeys(test for m in chosen for test in m.tests))
        status, failing, seconds = run_tests(copy_tree(workspace / "baseline"), baseline_tests)
        print(f"baseline (no mutation), {len(baseline_tests)} selections: "
              f"{'pass' if status == 0 else 'FAIL ' + ', '.join(failing)} ({seconds:.0f} s)", flush=True)
        if status != 0:
            print("the unmutated tests fail: fix them first, a mutation report means nothing otherwise")
            return 2
        survivors = []
        for mutation in chosen:
            tree = copy_tree(workspace / mutation.name)
            apply(mutation, tree)
            status, failing, seconds = run_tests(tree, mutation.tests)
            if status == 0:
                survivors.append(mutation.name)
            verdict = ("SURVIVED" if status == 0
                       else "caught by " + ", ".join(failing or [f"pytest exit status {status}"]))
            print(f"- {mutation.name} ({mutation.description}; {seconds:.0f} s): {verdict}", flush=True)
        print(f"{len(chosen) - len(survivors)} of {len(chosen)} mutations caught"
              + (f"; survivors: {', '.join(survivors)}" if survivors else ""))
        return 1 if survivors else 0
    finally:
        if args.keep:
            print(f"copies kept in {workspace}")
        else:
            shutil.rmtree(workspace, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
