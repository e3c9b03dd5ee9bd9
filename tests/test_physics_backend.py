"""The MuJoCo Warp backend against MuJoCo's C engine, on Warp's CPU device, for every task.

The same scenes stepped with the same actions by both backends agree to float32 tolerance (MuJoCo
Warp computes in float32) over a few env steps: states, observations, rewards, success.
"""

import mujoco
import numpy as np
import pytest
import torch

import hepi
from hepi.tasks.physics import BACKENDS, WarpBatch, make_batch, state_layout

# task -> (qpos, observation and reward tolerance after STEPS env steps): measured differences are
# ~1e-7 on the single-contact rigid tasks and ~1e-4 where contacts or flex bodies integrate
# float32 rounding (two agents, ropes, cloth); the bounds leave a factor of ~10.
TOLERANCE = {
    "rigid-sliding": 1e-5, "rigid-pushing": 1e-5, "rigid-insertion": 1e-5,
    "rigid-insertion-two-agents": 2e-3, "rope-closing": 1e-3, "rope-shaping": 2e-3, "cloth-hanging": 3e-3,
}
STEPS = 4


def _pair(task_id: str, num_envs: int = 2):
    cpu = hepi.make(task_id, num_envs=num_envs, seed=3, nthread=1)
    warp = hepi.make(task_id, num_envs=num_envs, seed=3, backend="mujoco-warp", warp_device="cpu")
    return cpu, warp


def _close(a: torch.Tensor, b: torch.Tensor, atol: float, what: str) -> None:
    err = (a - b).abs().max().item() if a.numel() else 0.0
    assert err <= atol, f"{what}: max difference {err:.3g} > {atol:.3g}"


@pytest.mark.parametrize("task_id", sorted(TOLERANCE))
def test_backends_agree_on_every_task(task_id):
    assert sorted(TOLERANCE) == sorted(hepi.list_tasks())
    cpu, warp = _pair(task_id)
    tol = TOLERANCE[task_id]
    obs_c, obs_w = cpu.reset(), warp.reset()
    gen = torch.Generator().manual_seed(0)
    for step in range(STEPS):
        for part in ("obj", "act"):
            a, b = getattr(obs_c, part), getattr(obs_w, part)
            _close(a.pos, b.pos, tol, f"{task_id} step {step} {part}.pos")
            scale = max(1.0, a.vec.abs().max().item())  # vec holds velocities (m/s) too
            _close(a.vec, b.vec, 10 * tol * scale, f"{task_id} step {step} {part}.vec")
        action = torch.rand((2, *cpu.action_shape), generator=gen) * 2 - 1
        obs_c, r_c, _, _, info_c = cpu.step(action)
        obs_w, r_w, _, _, info_w = warp.step(action)
        assert np.abs(cpu.qpos - warp.qpos).max() <= tol, f"{task_id} step {step}: qpos"
        _close(r_c, r_w, tol * max(1.0, r_c.abs().max().item()), f"{task_id} step {step}: reward")
        assert info_w["instabilities"] == info_c["instabilities"] == 0
        assert torch.equal(info_c["success"], info_w["success"])
    # a MuJoCo state restored on MuJoCo Warp gives MuJoCo's observation
    state = cpu.get_state()
    _close(cpu.observe().obj.pos, warp.set_state(state).obj.pos, 1e-6, f"{task_id}: set_state")


def test_warp_batch_keeps_unstepped_envs_and_resets_to_defaults():
    task = hepi.make("rigid-sliding", num_envs=3, seed=0, backend="mujoco-warp", warp_device="cpu")
    batch = task.batch
    assert isinstance(batch, WarpBatch)
    assert len(batch._groups) == 3  # three shapes: three world groups
    qpos, ctrl = batch.bind("qpos"), batch.bind("ctrl")
    assert np.shares_memory(qpos, batch.state) and qpos.shape == (3, task.model.nq)
    ctrl[:] = 0.5
    before = batch.state.copy()
    batch.step(np.array([1]), nstep=4)
    assert np.array_equal(batch.state[[0, 2]], before[[0, 2]])  # not stepped: untouched
    assert not np.array_equal(batch.state[1], before[1])
    time = batch.bind("time")
    assert time[1] == pytest.approx(before[1, 0] + 4 * task.model.opt.timestep, rel=1e-5)
    batch.reset(np.array([1]))
    reference = mujoco.MjData(task.models[1])
    assert np.array_equal(qpos[1], reference.qpos) and time[1] == 0.0
    data = batch.get_data(2)
    assert np.array_equal(data.qpos, qpos[2])
    with pytest.raises(ValueError, match="state fields only"):
        batch.bind("site_xpos")
    with pytest.raises(ValueError, match="keyframes"):
        batch.reset(keyframe=0)


def test_state_layout_matches_mujoco_batch():
    task = hepi.make("rigid-insertion", num_envs=2, seed=0, nthread=1)
    layout = state_layout(task.model)
    for name in ("qpos", "qvel", "ctrl", "mocap_pos", "mocap_quat", "xfrc_applied", "time"):
        offset, shape = layout[name]
        view = task.batch.bind(name)
        assert view.shape[1:] == shape, name
        size = int(np.prod(shape))
        assert np.array_equal(task.batch.state[:, offset:offset + size].reshape(view.shape), view), name


def test_unknown_backend_is_named():
    model = hepi.make("rigid-sliding", num_envs=1, nthread=1).model
    with pytest.raises(ValueError, match=r"unknown physics backend 'jax'.*mujoco-warp"):
        make_batch("jax", [model])
    assert BACKENDS == ("mujoco", "mujoco-warp")
    with pytest.raises(ValueError, match="unknown physics backend"):
        hepi.make("rigid-sliding", num_envs=1, backend="bullet")


def test_trainer_on_mujoco_warp(tmp_path, tiny_train_config):
    """hepi train backend=mujoco-warp: training and evaluation tasks on MuJoCo Warp (its CPU here)."""
    from hepi.rl.trainer import Trainer

    trainer = Trainer(tiny_train_config(backend="mujoco-warp", warp_device="cpu"), run_dir=tmp_path,
                      progress=False)
    assert isinstance(trainer.task.batch, WarpBatch)
    trainer.train()
    assert trainer.frames == 800 and isinstance(trainer._eval_task.batch, WarpBatch)
    assert (tmp_path / "best.pt").is_file()


def test_full_warp_buffers_count_as_mujoco_warnings():
    """Contacts or constraint rows dropped for want of buffer space raise the warning counters that
    tasks treat as an instability (the env is reset and counted), per world."""
    xml = """<mujoco><worldbody><geom type="plane" size="1 1 0.1"/>
    <body pos="0 0 0.05"><freejoint/><geom type="box" size="0.05 0.05 0.05"/></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    roomy = make_batch("mujoco-warp", [model, model], device="cpu")
    tight = make_batch("mujoco-warp", [model, model], device="cpu", sizes={"nconmax": 1, "njmax": 2})
    for batch in (roomy, tight):
        batch.step(np.array([1]), nstep=5)
    assert not roomy.warning.any()
    counts = tight.warning[:, :, 1]
    assert counts[0].sum() == 0  # not stepped
    assert counts[1, mujoco.mjtWarning.mjWARN_CONTACTFULL] == 1  # the box's corners: 4 contacts, room for 1
