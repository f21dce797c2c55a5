"""The GPU path cannot hide: the batched reacher, the DDPG baseline's update and a pretraining on
``cuda`` agree with the same computation on the CPU.

Every other test that trains passes ``device="cpu"``: its numbers (exact resumption, calibrated
learning bars) are the CPU's. These run only where torch sees a GPU (``pytest -m cuda``); TF32 is
switched off so that the comparison measures our code, not the card's reduced-precision matmuls.
Tolerances: float64 arm state 1e-9 rad per step for 200 steps; frames differ in under 0.1 % of
pixels (anti-aliased edges); float32 networks after 20 updates within 1e-4 (relative and
absolute); pretraining losses within 1e-3 relative over 10 batches.
"""

import numpy as np
import pytest
import torch

from reacher.learning.algorithms.ddpg import DDPG
from reacher.envs.planar import PlanarReacherVecEnv
from reacher.profiles import get_hyperparameters
from reacher.representations import MemorySpec, RandomActionMemory, pretrain

pytestmark = [
    pytest.mark.cuda,
    pytest.mark.skipif(not torch.cuda.is_available(),
                       reason="no CUDA device (torch.cuda.is_available() is False): run `pytest -m cuda` on a "
                              "machine with an NVIDIA GPU and a CUDA build of torch"),
]


@pytest.fixture(autouse=True)
def no_tf32():
    saved = torch.backends.cuda.matmul.allow_tf32, torch.backends.cudnn.allow_tf32
    torch.backends.cuda.matmul.allow_tf32 = torch.backends.cudnn.allow_tf32 = False
    yield
    torch.backends.cuda.matmul.allow_tf32, torch.backends.cudnn.allow_tf32 = saved


def test_batched_reacher_on_cuda_equals_the_cpu():
    n = 256
    actions = np.random.default_rng(4).uniform(-1, 1, size=(200, n, 2))
    cpu = PlanarReacherVecEnv(n, observation="both", device="cpu", dtype="float64")
    gpu = PlanarReacherVecEnv(n, observation="both", device="cuda", dtype="float64")
    cpu.reset(seed=7)
    gpu.reset(seed=7)
    for step_actions in actions:
        oc, rc, tc, uc, _ = cpu.step(torch.as_tensor(step_actions))
        og, rg, tg, ug, _ = gpu.step(torch.as_tensor(step_actions, device="cuda"))
        assert og["state"].device.type == "cuda" and og["pixels"].device.type == "cuda"
        np.testing.assert_allclose(og["state"].cpu().numpy(), oc["state"].numpy(), atol=1e-9)
        np.testing.assert_allclose(rg.cpu().numpy(), rc.numpy(), atol=1e-9)
        np.testing.assert_array_equal(tg.cpu().numpy(), tc.numpy())
        np.testing.assert_array_equal(ug.cpu().numpy(), uc.numpy())
        assert np.mean(og["pixels"].cpu().numpy() != oc["pixels"].numpy()) < 1e-3


def test_baseline_update_on_cuda_equals_the_cpu():
    hp = get_hyperparameters()
    cpu, gpu = (DDPG("reacher/PlanarReacher-v0", hp, seed=0, device="cpu"),
                DDPG("reacher/PlanarReacher-v0", hp, seed=0, device="cuda"))
    for a, b in zip(cpu.actor.parameters(), gpu.actor.parameters()):  # same seed, same initial weights
        torch.testing.assert_close(a, b.cpu(), rtol=0, atol=0)
    cpu.step = gpu.step = 1  # past the actor's delay, so that the actor is updated too
    rng = np.random.default_rng(0)
    for _ in range(20):
        batch = [torch.as_tensor(rng.uniform(-1, 1, size=shape), dtype=torch.float32)
                 for shape in [(64, 4), (64, 2), (64, 1), (64, 4), (64, 1)]]
        batch[4] = (batch[4] > 0.9).float()
        losses_cpu = cpu.update(*batch)
        losses_gpu = gpu.update(*[t.cuda() for t in batch])
        for a, b in zip(losses_cpu, losses_gpu):
            torch.testing.assert_close(b.cpu(), a, rtol=1e-4, atol=1e-4)
    for network in ("actor", "critic", "actor_target", "critic_target"):
        for a, b in zip(getattr(cpu, network).parameters(), getattr(gpu, network).parameters()):
            torch.testing.assert_close(b.detach().cpu(), a.detach(), rtol=1e-4, atol=1e-4)


def test_pretraining_on_cuda_equals_the_cpu(tmp_path):
    memory = RandomActionMemory.load_or_build(MemorySpec(episodes=3, steps=200, heldout_episodes=1, seed=2),
                                              tmp_path, progress=False)
    for kind in ("internal", "autoencoder", "forward"):
        cpu = pretrain(kind, memory, 10, seed=0, device="cpu", progress=False)
        gpu = pretrain(kind, memory, 10, seed=0, device="cuda", progress=False)
        np.testing.assert_allclose(gpu.losses.to_numpy(), cpu.losses.to_numpy(), rtol=1e-3, err_msg=kind)
        for a, b in zip(cpu.model.parameters(), gpu.model.parameters()):
            torch.testing.assert_close(b.detach().cpu(), a.detach(), rtol=1e-3, atol=1e-4)


@pytest.mark.parametrize("algorithm", ["distributed_ddpg", "async_ddpg"])
def test_the_lockstep_schedule_keeps_its_networks_on_cuda_and_follows_the_cpu(algorithm):
    """Four workers: every network on the GPU after a run. One worker, 300 steps: the episodes and
    the actor (after 60 updates) as on the CPU, returns within 1e-3 and parameters within 1e-4."""
    from reacher.learning.algorithms import ALGORITHMS
    from reacher.learning.training import train

    hp = get_hyperparameters(workers=4, schedule="lockstep")
    agent = ALGORITHMS[algorithm]("reacher/PlanarReacher-v0", hp, seed=0, device="cuda")
    agent.learn(400, progress=False)
    networks = agent.networks
    for module in (networks.actor, networks.critic, networks.actor_target, networks.critic_target):
        assert all(p.is_cuda for p in module.parameters())
    kwargs = dict(steps=300, seed=0, workers=1, max_episode_steps=50, schedule="lockstep", progress=False)
    gpu, cpu = train(algorithm, device="cuda", **kwargs), train(algorithm, device="cpu", **kwargs)
    assert gpu.record["length"].tolist() == cpu.record["length"].tolist()
    np.testing.assert_allclose(gpu.record["return"], cpu.record["return"], rtol=1e-3, atol=1e-3)
    for a, b in zip(gpu.actor.parameters(), cpu.actor.parameters()):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-4)
