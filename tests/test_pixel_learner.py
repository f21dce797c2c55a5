"""Beyond the thesis, the pixel learner (``SharedEncoderDDPG``): its n-step replay, its exact resume,
its actions against the thesis' two-front actor's, and the learning curve its runs keep."""

import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from reacher.experiments import read_record, run_experiments, run_specs
from reacher.learning.algorithms.diagnostics import action_spread, actor_saturation, probe_frames, probe_states
from reacher.learning.replay import NStepReturns
from reacher.learning.training import train
from reacher.profiles import PIXEL_LEARNER, get_profile

pytestmark = pytest.mark.usefixtures("no_orphans")
PIXELS = "reacher/PixelPlanarReacher-v0"


def test_n_step_rows_sum_the_discounted_rewards_and_bootstrap_from_the_state_after_them():
    returns, gamma = NStepReturns(3, 0.5), 0.5
    rows = [returns.add(f"s{t}", t, float(t + 1), f"s{t + 1}", False, False) for t in range(4)]
    assert rows[0] == rows[1] == []  # two rewards in: no row complete yet
    assert rows[2] == [("s0", 0, 1 + gamma * 2 + gamma ** 2 * 3, "s3", gamma ** 3)]
    assert rows[3] == [("s1", 1, 2 + gamma * 3 + gamma ** 2 * 4, "s4", gamma ** 3)]
    # the episode ends in a terminal state: the pending rows leave, shorter, without a bootstrap
    last = returns.add("s4", 4, 5.0, "s5", True, True)
    assert last == [("s2", 2, 3 + gamma * 4 + gamma ** 2 * 5, "s5", 0.0), ("s3", 3, 4 + gamma * 5, "s5", 0.0),
                    ("s4", 4, 5.0, "s5", 0.0)]
    # cut short by the time limit: they bootstrap from the last state, discounted by their length
    cut = NStepReturns(3, gamma)
    cut.add("a", 0, 1.0, "b", False, False)
    assert cut.add("b", 1, 1.0, "c", False, True) == [("a", 0, 1 + gamma, "c", gamma ** 2), ("b", 1, 1.0, "c", gamma)]
    with pytest.raises(ValueError, match="n_step=0"):
        NStepReturns(0, gamma)


def test_the_pixel_learner_resumes_exactly_and_its_networks_move(tmp_path, one_thread):
    """A run stopped where an episode ended goes on exactly as one that did not stop: the uint8
    frame memory with its n-step rows, the shared encoder, the twin critics, the noise's and the
    shifts' generators."""
    short = {**PIXEL_LEARNER, "max_episode_steps": 100, "warmup_steps": 100, "batch_size": 8, "replay_size": 1000}
    straight = train("shared_encoder_ddpg", PIXELS, steps=300, seed=1, progress=False, device="cpu", **short)
    split = int(straight.record["step"].iloc[1])  # where the second episode ended, past the warm-up
    assert 100 < split < 300
    checkpoint = tmp_path / "learner.pt"
    train("shared_encoder_ddpg", PIXELS, steps=split, seed=1, progress=False, device="cpu", checkpoint=checkpoint,
          **short)
    resumed = train("shared_encoder_ddpg", PIXELS, steps=300, seed=1, progress=False, device="cpu",
                    checkpoint=checkpoint, **short)
    columns = ["episode", "success", "return", "length", "step"]
    assert resumed.record[columns].equals(straight.record[columns])
    for a, b in zip([*straight.actor.parameters(), *straight.critic.parameters()],
                    [*resumed.actor.parameters(), *resumed.critic.parameters()]):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    fresh = train("shared_encoder_ddpg", PIXELS, steps=100, seed=1, progress=False, device="cpu", **short)
    moved = max(float((a - b).abs().max()) for a, b in zip(straight.critic.parameters(), fresh.critic.parameters()))
    assert moved > 1e-4  # 100 updates (100 steps at update_every 2, less the warm-up) moved encoder and critics


def test_the_pixel_learners_tested_policy_acts_as_it_did_in_training(one_thread):
    """The actor a record is tested with (``actor_cpu``) gives the actions the learner took without
    noise: its linear head's clipped, not squashed by a tanh (a tanh would give 0.76 for 1.0)."""
    from reacher.learning.algorithms import SharedEncoderDDPG
    from reacher.profiles import get_hyperparameters
    hp = get_hyperparameters(**{**PIXEL_LEARNER, "max_episode_steps": 100, "warmup_steps": 50, "batch_size": 8,
                                "replay_size": 1000, "update_every": 1})
    agent = SharedEncoderDDPG(PIXELS, hp, seed=3)
    agent.learn(400, progress=False)
    frames = probe_frames(probe_states(64, seed=7))
    learner = torch.stack([torch.as_tensor(agent.act(frame.numpy(), explore=False), dtype=torch.float32)
                           for frame in frames])
    with torch.no_grad():
        tested = agent.actor_cpu()(frames)
        preactivation = agent.actor_cpu().preactivation(frames)
    torch.testing.assert_close(tested, learner, rtol=0, atol=1e-6)
    assert float(preactivation.abs().max()) > 0.3, "the actions are too small to tell a clip from a tanh"


def final_actions(method: str, seed: int, updates: int) -> dict:
    """Saturation and action spread over 256 probe frames of ``method``'s actor after 500 warm-up
    steps and ``updates`` updates (one a step) on pixels: the thesis' DDPG with its own values, the
    pixel learner with :data:`PIXEL_LEARNER`'s."""
    overrides = {**(PIXEL_LEARNER if method == "shared_encoder_ddpg" else {}), "warmup_steps": 500, "update_every": 1}
    result = train(method, PIXELS, steps=500 + updates, seed=seed, progress=False, device="cpu", **overrides)
    frames = probe_frames(probe_states(256, seed=7))
    return {**actor_saturation(result.actor, frames), **action_spread(result.actor, frames)}


LEARNER_UPDATES, THESIS_UPDATES = 500, 1000
"""Updates before the check: the pixel learner's actions vary across frames from 500 on; the
thesis' actor is at a corner by 500 in 4 of 5 seeds, and saturated on most frames by 1 000 in all."""


def responsive(actions: dict) -> bool:
    """Whether an actor's actions answer the frame: most probe frames unsaturated, and each action's
    SD across them above 0.1 (a tenth of its half-range)."""
    return actions["saturated_share"] < 0.5 and min(actions["action_sd"]) > 0.1


def test_the_pixel_learners_actions_answer_the_frame_where_the_thesis_actor_saturates(one_thread):
    """After 500 updates on pixels (seed 0) the pixel learner, its encoder shared and trained by
    the critic, saturates on no probe frame and each of its actions varies across frames; after
    1 000 the thesis' two-front DDPG does neither (seed 0: every frame at one corner).

    Measured (``final_actions``, one thread, a loaded 2-core machine). The pixel learner after 500
    updates, seeds 0–5: saturated share 0.00 each, each action's SD 0.48–0.73. The thesis' DDPG
    after 500 updates, seeds 0–3: every frame at one corner, spread ≤ 1.6e-6; seed 4: 26 % of frames
    saturated, SDs 0.91 and 0.75 (responsive, so 500 would be too few); after 1 000: seed 0 every
    frame at a corner (spread 5e-9), seed 1 too (1.4e-6), seed 4 79 % saturated, the elbow's SD 0.006. No
    measured seed fails the side it checks (0 of 6 and 0 of 3). The run is deterministic on
    one thread, so a busy machine changes nothing; a CPU with other kernels (AVX-512) changes the
    numbers as another seed would, so the false-failure rate is a seed's: none in those measured. A
    degenerate learner fails it: a tanh output (every frame saturated by 250 updates), any constant
    action (SDs 0), a spinning arm (saturated)."""
    thesis = final_actions("ddpg", 0, THESIS_UPDATES)
    learner = final_actions("shared_encoder_ddpg", 0, LEARNER_UPDATES)
    assert not responsive(thesis) and thesis["at_corner"], thesis
    assert responsive(learner) and not learner["constant"], learner


def test_a_pixel_run_keeps_its_learning_curve_across_an_interruption(tmp_path, one_thread):
    """A run whose protocol keeps a learning curve, killed after one point was tested and resumed from
    a checkpoint past that point (as a run carried across machines is), records that point as it was
    tested, not again on the later actor its checkpoint holds; its record holds the diagnostics on
    frames at every point, and its progress files are gone. A checkpoint past a point that was never
    tested (its curve file lost) leaves that point out instead of testing the later actor as it."""
    changes = {"pixel_ablation_steps": 2600, "curve_points": 2, "test_episodes": 4}
    arguments = ["pixel_ablation_full", "--profile", "smoke", "--processes", "1",
                 *(f"--set={name}={value}" for name, value in changes.items())]
    smoke = get_profile("smoke", **changes)
    straight_dir, resumed_dir = tmp_path / "straight", tmp_path / "resumed"
    environment = {**os.environ, "OMP_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-m", "reacher.experiments", "run", *arguments], check=True, capture_output=True,
                   env={**environment, "REACHER_OUTPUT": str(straight_dir)})
    sweep = subprocess.Popen([sys.executable, "-m", "reacher.experiments", "run", *arguments],
                             env={**environment, "REACHER_OUTPUT": str(resumed_dir)}, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
    os.environ["REACHER_OUTPUT"] = str(resumed_dir)
    try:
        spec = run_specs("pixel_ablation_full", smoke)[0]
        deadline = time.monotonic() + 300
        while not spec.curve_progress().exists() and time.monotonic() < deadline and sweep.poll() is None:
            time.sleep(0.05)
        os.killpg(sweep.pid, signal.SIGKILL)
        sweep.wait()
        assert spec.curve_progress().exists() and not spec.path().exists(), "the run was not killed between its points"
        # what a longer run leaves when it is stopped: its checkpoint past the point already tested
        config = spec.config
        train(config["method"], config["env_id"], steps=2400, seed=spec.seed, device="cpu", progress=False,
              checkpoint=spec.checkpoint(), **config["hyperparameters"])
        resumed = run_experiments("pixel_ablation_full", smoke, processes=1, progress=False)["pixel_ablation_full"][0]
        assert not any(path.exists() for path in spec.progress_files())
        spec.path().unlink()  # the same run again, from a checkpoint past its point and no curve file
        train(config["method"], config["env_id"], steps=2400, seed=spec.seed, device="cpu", progress=False,
              checkpoint=spec.checkpoint(), **config["hyperparameters"])
        carried = run_experiments("pixel_ablation_full", smoke, processes=1, progress=False)["pixel_ablation_full"][0]
    finally:
        del os.environ["REACHER_OUTPUT"]
    assert carried.diagnostics["curve"] == [] and carried.diagnostics["final"]["step"] == 2600
    straight = read_record(next((straight_dir / "results" / "smoke" / "pixel_ablation_full").glob("*.json")))
    point, = straight.diagnostics["curve"]
    assert point["step"] == 1300 and len(point["episode_steps"]) == config["curve_episodes"]
    clock = "training_wall_time"  # the only thing a resumed run may differ in
    assert [{k: v for k, v in p.items() if k != clock} for p in resumed.diagnostics["curve"]] == [
        {k: v for k, v in point.items() if k != clock}]
    for stage in ("early", "final"):
        assert ({"saturated_share", "action_spread", "action_sd", "constant", "sign_agreement"}
                <= set(straight.diagnostics[stage]))
