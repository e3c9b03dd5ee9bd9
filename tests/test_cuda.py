"""The CUDA path: networks, TRPL's projection, the trainer and MuJoCo Warp on an NVIDIA GPU.

Each test compares the GPU against the CPU on the same inputs. They skip where torch sees no CUDA
device (the CPU suite); benchmarks/device_check.sh runs them on a GPU machine.
"""

import pytest
import torch

import hepi
from hepi.nn import POLICIES, make_critic, make_policy
from hepi.nn.synthetic import SPECS, random_graph
from hepi.rl.trpl import project

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="torch sees no CUDA GPU here")
CUDA = torch.device("cuda")


@pytest.mark.parametrize("model", sorted(POLICIES))
@pytest.mark.parametrize("task_id", ["rigid-sliding", "rigid-insertion", "cloth-hanging"])
def test_policy_and_critic_on_cuda_match_the_cpu(model, task_id):
    spec = SPECS[task_id]
    torch.manual_seed(0)
    small = {"hidden": 16} if model in ("gnn", "heterognn", "transformer") else {"ori_dim": 4, "hidden": 16}
    policy = make_policy(model, spec, **small)
    critic = make_critic(spec, hidden=16)
    graph = random_graph(spec, batch=6, seed=1)
    mean_c, std_c = policy.mean_std(graph)
    value_c = critic(graph)
    (mean_c.square().sum() + value_c.sum()).backward()
    grads_c = [p.grad.clone() for p in policy.parameters() if p.grad is not None]
    policy.zero_grad(), critic.zero_grad()
    policy.to(CUDA), critic.to(CUDA)
    on_gpu = graph.to(CUDA)
    mean_g, std_g = policy.mean_std(on_gpu)
    value_g = critic(on_gpu)
    (mean_g.square().sum() + value_g.sum()).backward()
    grads_g = [p.grad.cpu() for p in policy.parameters() if p.grad is not None]
    torch.testing.assert_close(mean_g.cpu(), mean_c, atol=1e-4, rtol=1e-3)
    torch.testing.assert_close(std_g.cpu(), std_c, atol=1e-4, rtol=1e-3)
    torch.testing.assert_close(value_g.cpu(), value_c, atol=1e-4, rtol=1e-3)
    for g_gpu, g_cpu in zip(grads_g, grads_c, strict=True):
        torch.testing.assert_close(g_gpu, g_cpu, atol=1e-3, rtol=1e-2)


@pytest.mark.parametrize("kind", ["kl", "w2", "frobenius"])
def test_trust_region_projection_on_cuda_matches_the_cpu(kind):
    g = torch.Generator().manual_seed(0)
    mean, old_mean = torch.randn(512, 6, generator=g), torch.randn(512, 6, generator=g)
    var, old_var = torch.rand(512, 6, generator=g) + 0.1, torch.rand(512, 6, generator=g) + 0.1
    out_c = project(kind, mean, var, old_mean, old_var, 0.05, 0.005)
    out_g = project(kind, *(t.to(CUDA) for t in (mean, var, old_mean, old_var)), 0.05, 0.005)
    for a, b in zip(out_g, out_c, strict=True):
        torch.testing.assert_close(a.cpu(), b, atol=1e-5, rtol=1e-4)


@pytest.mark.parametrize("autocast", [False, True])
def test_trainer_iterates_on_cuda(tmp_path, tiny_train_config, autocast):
    from hepi.rl.trainer import Trainer

    trainer = Trainer(tiny_train_config(device="cuda", autocast=autocast), run_dir=tmp_path, progress=False)
    trainer.train()
    assert trainer.frames == 800 and (tmp_path / "best.pt").is_file()
    assert next(trainer.policy.parameters()).device.type == "cuda"


def test_mujoco_warp_on_cuda_matches_mujoco():
    pytest.importorskip("mujoco_warp")
    cpu = hepi.make("rigid-insertion", num_envs=4, seed=3, nthread=1)
    gpu = hepi.make("rigid-insertion", num_envs=4, seed=3, backend="mujoco-warp", warp_device="cuda:0")
    cpu.reset(), gpu.reset()
    g = torch.Generator().manual_seed(0)
    for _ in range(4):  # the first steps compile and capture, later ones replay the CUDA graphs
        action = torch.rand((4, *cpu.action_shape), generator=g) * 2 - 1
        obs_c, r_c, *_ = cpu.step(action)
        obs_g, r_g, *_ = gpu.step(action)
    torch.testing.assert_close(obs_g.obj.pos, obs_c.obj.pos, atol=1e-4, rtol=0)
    torch.testing.assert_close(r_g, r_c, atol=1e-4, rtol=1e-3)
