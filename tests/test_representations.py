"""Thesis 6.2's learned state representations: the random-action memory, the state models, their
pretraining, and the DDPG on pixels seen through a frozen model."""

import json
import os
import signal
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np
import pytest
import torch

from reacher.envs.kinematics import STEP_ANGLE
from reacher.envs.planar import PlanarReacherEnv
from reacher.envs.planar_rendering import FastRenderer
from reacher.learning.evaluation import evaluate_policy
from reacher.experiments import run_experiments, run_specs
from reacher.learning.policies import RandomPolicy
from reacher.profiles import get_profile
from reacher.representations import (
    MODEL_KINDS, MemorySpec, RandomActionMemory, architecture_table, build_state_model, heldout_errors,
    load_state_model, pretrain, save_state_model, state_errors,
)
from reacher.representations.encoded import StateModelObservation
from reacher.representations.models import state_loss

pytestmark = pytest.mark.usefixtures("no_orphans")
SMOKE = get_profile("smoke")


@pytest.fixture(scope="module")
def memory(tmp_path_factory):
    spec = MemorySpec(episodes=6, heldout_episodes=2, background_noise=True, seed=3)
    return RandomActionMemory.load_or_build(spec, tmp_path_factory.mktemp("memories"), progress=False)


def test_memory_holds_frames_states_actions_and_next_states_of_random_episodes(memory):
    states, actions, after = np.asarray(memory.states), np.asarray(memory.actions), np.asarray(memory.next_states)
    assert memory.frames.shape == (8000, 64, 64) and memory.frames.dtype == np.uint8
    assert isinstance(memory.frames, np.memmap)  # read from disk by index, never loaded whole
    # each next state is the state after its action: joints turned by 2°·a, the target unchanged
    turned = np.remainder(states[:, :2] + actions * STEP_ANGLE / np.pi + 1.0, 2.0) - 1.0
    assert np.allclose(after[:, :2], turned, atol=1e-5) and np.array_equal(after[:, 2:], states[:, 2:])
    assert np.all(np.abs(actions) <= 1) and actions.std() > 0.5  # uniform on [-1, 1]: SD 0.577
    # each frame is the rendering of its state, the background pattern included
    renderer = FastRenderer(64, background_noise=True)
    rows = np.array([0, 999, 1000, 4321, 7999])
    drawn = renderer.render(states[rows, :2].astype(np.float64) * np.pi, states[rows, 2:].astype(np.float64))
    assert np.array_equal(drawn, memory.frames[rows])
    # episodes start anew at random: 8 slots, 8 different starting targets
    assert len({tuple(states[e * 1000, 2:]) for e in range(8)}) == 8
    assert set(memory.train_indices).isdisjoint(memory.heldout_indices) and len(memory.heldout_indices) == 2000
    train_mean = np.asarray(memory.frames[:6000], dtype=np.float64).mean(axis=0) / 255
    assert np.allclose(memory.mean_frame, train_mean, atol=1e-5)


def test_an_interrupted_memory_generation_leaves_nothing_that_reads_as_a_memory(tmp_path):
    spec = MemorySpec(episodes=400, heldout_episodes=1, seed=1)
    script = ("import sys; from pathlib import Path; "
              "from reacher.representations import MemorySpec, RandomActionMemory;"
              "RandomActionMemory.load_or_build(MemorySpec(episodes=400, heldout_episodes=1, seed=1), "
              "Path(sys.argv[1]), progress=False)")
    build = subprocess.Popen([sys.executable, "-c", script, str(tmp_path)], start_new_session=True)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("*.partial-*/frames.npy")) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    assert build.poll() is None, "the generation finished before it could be interrupted"
    os.killpg(build.pid, signal.SIGKILL)
    build.wait()
    assert not (tmp_path / spec.name).exists()
    with pytest.raises(FileNotFoundError, match="no meta.json"):
        RandomActionMemory(tmp_path / spec.name)


def test_bad_memory_and_model_arguments_are_clear_errors(memory, tmp_path):
    with pytest.raises(ValueError, match="memory episodes=0; expected a positive int"):
        MemorySpec(episodes=0)
    with pytest.raises(ValueError, match="unknown state model 'beta_vae'"):
        build_state_model("beta_vae")
    with pytest.raises(ValueError, match="mean_removal=True applies to the autoencoders, not to the internal"):
        build_state_model("internal", mean_removal=True)
    with pytest.raises(ValueError, match="channels=2; expected 1"):
        build_state_model("pixel_autoencoder", channels=2)
    with pytest.raises(ValueError, match="pixel_forward model only, and that model needs one"):
        build_state_model("pixel_forward")
    with pytest.raises(ValueError, match="teacher must be a PixelAutoencoder, not InternalModel"):
        build_state_model("pixel_forward", teacher=build_state_model("internal"))
    with pytest.raises(ValueError, match="memory env='mujoco'; expected one of"):
        MemorySpec(episodes=1, env="mujoco")
    with pytest.raises(ValueError, match="no background pattern"):
        MemorySpec(episodes=1, env="dart", background_noise=True)
    with pytest.raises(ValueError, match="batches=0"):
        pretrain("internal", memory, 0)
    with pytest.raises(FileNotFoundError, match="no state model at"):
        load_state_model(tmp_path / "missing.pt")
    with pytest.raises(ValueError, match="needs an environment that observes 64×64 uint8 frames"):
        StateModelObservation(PlanarReacherEnv(observation="state"), build_state_model("internal"))


def test_angle_errors_are_measured_on_the_circle():
    true = np.array([[0.99, -0.5, 0.1, 0.2]], dtype=np.float32)
    wrapped = np.array([[-0.99, -0.5, 0.1, 0.2]], dtype=np.float32)  # 178.2° and −178.2°: 3.6° apart
    errors = state_errors(wrapped, true)
    assert errors["shoulder_error_deg"] == pytest.approx(3.6, abs=1e-3) and errors["elbow_error_deg"] == 0
    far = state_errors(np.array([[0.0, 0.5, 0.1 + 0.45, 0.2]], dtype=np.float32), true)
    assert (far["shoulder_error_deg"] == pytest.approx(178.2, abs=1e-3)
            and far["target_error_reach"] == pytest.approx(0.5))
    # the loss agrees: a wrapped prediction costs what a 3.6° one does
    assert float(state_loss(torch.tensor(wrapped), torch.tensor(true))) == pytest.approx((0.02 ** 2) / 4, rel=1e-3)


@pytest.mark.parametrize("kind", MODEL_KINDS)
def test_every_state_model_encodes_frames_and_describes_its_layers(kind):
    model = build_state_model(kind, mean_removal=kind == "autoencoder")
    frames = torch.randint(0, 256, (3, 64, 64, 1), dtype=torch.uint8)
    code = model.encode(frames)
    assert code.shape == (3, {"internal": 4, "autoencoder": 30, "forward": 10}[kind]) == (3, model.code_dim)
    if kind == "forward":
        assert ((code > 0) & (code < 1)).all()  # sigmoid units
    table = architecture_table(model)
    assert (table["parameters"].iloc[-1] == sum(p.numel() for p in model.parameters())
            == table["parameters"].iloc[:-1].sum())
    assert table["type"].tolist().count("Conv2d") == 2


def test_pretraining_learns_the_states_of_held_out_episodes(tmp_path, one_thread):
    """An internal model after 300 batches of 250 from 200 short random episodes predicts the states
    of 20 held-out episodes far better than the training split's mean state does. Calibrated (one
    thread, seeds 0–2): shoulder 24–28° against the mean's 76°, elbow 32–39° against 86°, target
    0.41–0.43 of the reach against 0.73; the bars (0.5, 0.6, 0.75 of the mean's) leave a margin of at
    least 25 % to the worst seed. Seeded and single-threaded, the run is the same whether the
    machine is idle or busy, so its false-failure rate is 0 in those 3 seeds."""
    spec = MemorySpec(episodes=200, steps=50, heldout_episodes=20, background_noise=True, seed=3)
    memory = RandomActionMemory.load_or_build(spec, tmp_path, progress=False)
    errors = heldout_errors(pretrain("internal", memory, 300, seed=0, progress=False, device="cpu").model, memory)
    mean_state = np.asarray(memory.states[memory.train_indices]).mean(axis=0)
    baseline = state_errors(np.tile(mean_state, (len(memory.heldout_indices), 1)),
                            np.asarray(memory.states[memory.heldout_indices]))
    assert errors["shoulder_error_deg"] < 0.5 * baseline["shoulder_error_deg"], (errors, baseline)
    assert errors["elbow_error_deg"] < 0.6 * baseline["elbow_error_deg"], (errors, baseline)
    assert errors["target_error_reach"] < 0.75 * baseline["target_error_reach"], (errors, baseline)


def test_an_interrupted_pretraining_resumes_exactly(memory, tmp_path, one_thread):
    straight = pretrain("autoencoder", memory, 40, seed=0, progress=False, device="cpu", mean_removal=True)
    checkpoint = tmp_path / "autoencoder.pt"
    pretrain("autoencoder", memory, 20, seed=0, progress=False, device="cpu", checkpoint=checkpoint, mean_removal=True)
    resumed = pretrain("autoencoder", memory, 40, seed=0, progress=False, device="cpu", checkpoint=checkpoint,
                       mean_removal=True)
    for a, b in zip(straight.model.state_dict().values(), resumed.model.state_dict().values()):
        assert torch.equal(a, b)
    assert resumed.losses.equals(straight.losses) and resumed.batches == 40
    with pytest.raises(ValueError, match="holds a autoencoder model"):
        pretrain("forward", memory, 40, seed=0, progress=False, device="cpu", checkpoint=checkpoint)


def test_the_autoencoder_with_mean_removal_adds_the_mean_back(memory):
    model = build_state_model("autoencoder", mean_removal=True, mean_frame=memory.mean_frame)
    frames = torch.from_numpy(np.array(memory.frames[:2]))
    with torch.no_grad():
        centred = model.decoder(model.encode(frames))
        assert torch.allclose(model.reconstruct(frames), centred + torch.from_numpy(memory.mean_frame))


def test_the_encoded_reacher_observes_only_the_models_output(tmp_path):
    model = build_state_model("internal")
    path = tmp_path / "model.pt"
    save_state_model(model, path)
    env = gym.make("reacher/EncodedPlanarReacher-v0", model=str(path), background_noise=True)
    assert env.unwrapped.observation == "pixels"  # the physical states are not observed
    observation, _ = env.reset(seed=4)
    frame = env.unwrapped._observe()
    with torch.no_grad():
        expected = load_state_model(path).encode(torch.from_numpy(frame)[None])[0].numpy()
    assert observation.shape == (4,) and np.allclose(observation, expected, atol=1e-6)
    # the batched form plays the planar reacher's test episodes: same seeds, same outcomes
    policy = RandomPolicy(0)
    encoded = evaluate_policy(policy, "reacher/EncodedPlanarReacher-v0", episodes=6, seed=100, model=str(path))
    planar = evaluate_policy(RandomPolicy(0), "reacher/PlanarReacher-v0", episodes=6, seed=100)
    assert np.array_equal(encoded.lengths, planar.lengths) and np.array_equal(encoded.successes, planar.successes)



def test_the_batched_encoded_reacher_encodes_the_last_frames_of_ended_episodes_and_resumes_its_arms(tmp_path):
    """A learner stores ``info["final_obs"]`` as an ended episode's s': it must be a code like every
    observation (it was the raw frame, which a replay memory of codes refused), and the batch's
    state (for the lockstep schedule's checkpoints) is its arms'."""
    from reacher.registry import make_vec_env

    path = tmp_path / "model.pt"
    save_state_model(build_state_model("internal"), path)
    env = make_vec_env("reacher/EncodedPlanarReacher-v0", 3, model=str(path), max_episode_steps=5)
    env.reset(seed=7)
    saved = env.state_dict()
    for _ in range(5):
        observations, _, terminated, truncated, info = env.step(np.zeros((3, 2), dtype=np.float32))
    assert (terminated | truncated).all() and info["final_obs"].shape == observations.shape == (3, 4)
    env.load_state_dict(saved)  # back to the first step: the same five steps end the same way
    for _ in range(5):
        again, _, _, _, info_again = env.step(np.zeros((3, 2), dtype=np.float32))
    assert np.allclose(info_again["final_obs"], info["final_obs"]) and np.allclose(again, observations)

def test_a_ddpg_run_on_a_state_model_reuses_its_pretraining_and_links_its_record(tmp_path, monkeypatch):
    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    records = run_experiments(["hybrid_forward_clean"], "smoke", processes=2, progress=False)["hybrid_forward_clean"]
    (pretraining,) = run_specs("pretrain_forward_clean", SMOKE)
    assert len(records) == SMOKE.pretrain_runs * SMOKE.hybrid_runs
    written = json.loads(pretraining.path().read_text())
    stamp = pretraining.model_path().stat().st_mtime_ns
    for record in records:
        link = record.extra["representation"]
        assert link["key"] == pretraining.key and link["errors"] == written["errors"]
        assert (record.config["env_id"] == "reacher/EncodedPlanarReacher-v0"
                and record.tests[0].episodes == SMOKE.test_episodes)
    # more runs on the same model: the model is not trained again
    run_experiments(["hybrid_forward_clean"], get_profile("smoke", hybrid_runs=3), processes=1, progress=False)
    assert pretraining.model_path().stat().st_mtime_ns == stamp
    assert len(list((tmp_path / "results/smoke/pretrain_forward_clean").glob("*.json"))) == 1


def test_a_failed_pretraining_is_reported_and_its_ddpg_runs_are_not_started(tmp_path, monkeypatch):
    """The memories' folder is a file, so the pretraining fails for real: the sweep names it, and
    names each DDPG run that needed it instead of running it on no model."""
    from reacher.experiments import ExperimentError

    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    (tmp_path / "results").mkdir(parents=True)
    (tmp_path / "results" / "memories").write_text("not a folder")
    with pytest.raises(ExperimentError) as raised:
        run_experiments(["hybrid_internal_clean"], "smoke", processes=2, progress=False)
    message = str(raised.value)
    assert f"{SMOKE.hybrid_runs + 1} of {SMOKE.hybrid_runs + 1} runs failed" in message
    assert message.count("its required run pretrain_internal_clean") == SMOKE.hybrid_runs
    assert not list((tmp_path / "results" / "smoke").glob("hybrid_internal_clean/*.json"))


def test_a_run_on_a_model_with_no_record_names_the_pretraining_to_run(tmp_path, monkeypatch):
    """Computed by itself (not through the sweep, which orders the pretraining first), a DDPG run on a
    state model whose pretraining has no record says which experiment to run, and writes nothing."""
    from reacher.experiments.execution import execute_run

    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    (spec, *_) = run_specs("hybrid_forward_clean", SMOKE)
    with pytest.raises(FileNotFoundError, match=r"has no record yet; run pretrain_forward_clean first"):
        execute_run(spec)
    assert not spec.path().exists() and not any(path.is_file() for path in tmp_path.rglob("*"))


def test_the_memories_command_lists_the_cached_memories_and_deletes_them_on_request(tmp_path, monkeypatch, capsys):
    """Every profile reads one copy of a memory under results/memories/; `memories` prints each with
    its size on disk (the frames alone: episodes × steps × 64 × 64 bytes), and `--delete` removes them."""
    from reacher.experiments.__main__ import main
    from reacher.paths import memories_dir

    monkeypatch.setenv("REACHER_OUTPUT", str(tmp_path))
    spec = MemorySpec(episodes=2, steps=100, heldout_episodes=1, seed=5)
    RandomActionMemory.load_or_build(spec, memories_dir(), progress=False)
    main(["memories"])
    listed = capsys.readouterr().out
    size = float(listed.split(spec.name)[1].split("MiB")[0].replace(",", "")) * 2**20
    assert 3 * 100 * 64 * 64 <= size < 2 * 3 * 100 * 64 * 64 + 2**20, listed
    assert "in all: 1 memories" in listed
    main(["memories", "--delete"])
    assert f"deleted {spec.name}" in capsys.readouterr().out
    assert not (tmp_path / "results" / "memories" / spec.name).exists()
