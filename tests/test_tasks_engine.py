"""The batched task engine (hepi/tasks/base.py), exercised through rigid-sliding; what every task keeps
(spec, determinism, bad actions) is tests/test_contract_tasks.py."""

import mujoco
import mujoco.batch
import numpy as np
import pytest
import torch

import hepi
from hepi.tasks.registry import list_tasks, task_class
from hepi.tasks.rigid_sliding import RigidSliding


def zero_action(task):
    return torch.zeros(task.num_envs, *task.action_shape)


def random_actions(task, steps, seed):
    g = torch.Generator().manual_seed(seed)
    return [torch.rand(task.num_envs, *task.action_shape, generator=g) * 2 - 1 for _ in range(steps)]


def test_reset_repeats_the_same_scenes():
    task = hepi.make("rigid-sliding", 5, seed=7)
    first = task.reset().obj.pos.clone()
    for a in random_actions(task, 3, seed=0):
        task.step(a)
    assert torch.equal(task.reset().obj.pos, first)


def test_the_horizon_truncates_and_auto_resets():
    task = hepi.make("rigid-sliding", 4, seed=0, shapes=("hexagon",))
    task.reset()
    a = zero_action(task)
    before = None
    for t in range(1, task.HORIZON + 1):
        obs, reward, terminated, truncated, info = task.step(a)
        assert info["episode_step"] == t and not terminated.any()  # no early end: only the time limit
        assert bool(truncated.all()) == (t == task.HORIZON) and bool(truncated.any()) == (t == task.HORIZON)
        if t == task.HORIZON - 1:
            before = obs.obj.pos
    assert task.episode_step == 0
    # zero actions hold the objects still, so only the auto-reset changes them
    assert not torch.allclose(obs.obj.pos, before)


def test_last_step_weights_and_dt_scaling():
    task = hepi.make("rigid-sliding", 3, seed=0)
    task.reset()
    acts = random_actions(task, task.HORIZON, seed=2)
    for t, a in enumerate(acts, start=1):
        _, reward, _, _, info = task.step(a)
        terms = info["reward_terms"]
        last = t > task.HORIZON - 2
        w = {"goal": 4.0 if last else 0.8, "rot": 2.0 if last else 0.4, "obj_vel": 0.1, "action_rate": 0.002}
        expected = -0.04 * sum(w[k] * terms[k].double() for k in w)
        torch.testing.assert_close(reward.double(), expected, rtol=1e-5, atol=1e-7)


def test_meta_device_action_rejected():
    task = hepi.make("rigid-sliding", 2, seed=0)
    task.reset()
    with pytest.raises(ValueError, match="device"):
        task.step(torch.zeros(2, 1, 2, 2, device="meta"))


def test_bad_options_and_task_id():
    with pytest.raises(ValueError, match="rigid-sliding"):
        hepi.make("rigid-slidng", 2)
    with pytest.raises(ValueError, match="valid options"):
        hepi.make("rigid-sliding", 2, colour="red")
    with pytest.raises(ValueError, match="choose from"):
        hepi.make("rigid-sliding", 2, shapes=("circle",))
    with pytest.raises(ValueError, match="tuple of names"):
        hepi.make("rigid-sliding", 2, shapes=3)
    with pytest.raises(ValueError, match="choose from"):
        hepi.make("rigid-sliding", 2, resolution="medium")
    with pytest.raises(ValueError, match="choose from"):
        hepi.make("rigid-sliding", 2, yaw_rule="magic")
    with pytest.raises(ValueError, match="knn_k"):
        hepi.make("rigid-sliding", 2, knn_k=0)
    with pytest.raises(ValueError, match="num_envs"):
        hepi.make("rigid-sliding", 0)


@pytest.mark.parametrize("name", ["spec", "seed", "dt", "options", "qpos", "reset", "HORIZON", "_rng"])
def test_an_option_may_not_take_a_task_attribute_name(name):
    with pytest.raises(TypeError, match=f"{name!r}.*BatchedTask attributes"):
        type("Shadowing", (RigidSliding,), {"OPTIONS": {**RigidSliding.OPTIONS, name: 1}})


def test_options_are_read_from_the_resolved_mapping_only():
    task = hepi.make("rigid-sliding", 2, shapes="plus", knn_k=4)
    assert task.options["shapes"] == task.shapes == ("plus",) and task.options["knn_k"] == 4
    assert task.options["yaw_rule"] == "along" and task.options["features"] == "paper"
    assert not hasattr(task, "knn_k") and not hasattr(task, "yaw_rule")  # no attribute per option
    with pytest.raises(TypeError):
        task.options["knn_k"] = 5  # fixed when the task is built (its spec and models follow them)


@pytest.mark.parametrize("task_id", list_tasks())
def test_every_model_steps_at_physics_dt_and_the_env_dt_is_derived_once(task_id):
    cls = task_class(task_id)
    slow = type(cls.__name__, (cls,), {"PHYSICS_DT": cls.PHYSICS_DT / 2})
    for task in (cls(2), slow(2)):
        assert {m.opt.timestep for m in task.models} == {task.PHYSICS_DT}
        assert task.dt == task.spec.dt == type(task).env_dt() == task.DECIMATION * task.PHYSICS_DT
    assert slow(2).dt == cls.env_dt() / 2


def test_blow_up_resets_env_and_is_counted(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to MUJOCO_LOG.TXT in the cwd
    task = hepi.make("rigid-sliding", 4, seed=0)
    task.reset()
    task.qvel[1, 0] = 1e9  # a huge velocity: MuJoCo warns / the state leaves its bounds
    task.qpos[2, 1] = np.nan
    obs, reward, terminated, truncated, info = task.step(torch.full_like(zero_action(task), 0.5))
    assert info["instabilities"] == 2 and task.total_instabilities == 2
    assert torch.isfinite(reward).all() and torch.isfinite(obs.obj.pos).all()
    assert np.abs(task.qpos[[1, 2], :2]).max() <= 1.0 + 1e-9  # back inside the sample space
    # the blown-up episodes ended (a learner must not bootstrap across the new scene); others go on
    assert truncated.tolist() == [False, True, True, False] and not terminated.any()
    # the new scenes start without an action history: a_{-1} = 0, as at an episode's start
    assert (task._prev_action[[1, 2]] == 0).all() and (task._prev_action[[0, 3]] != 0).all()
    _, _, _, truncated, info = task.step(zero_action(task))
    assert info["instabilities"] == 0 and task.total_instabilities == 2 and not truncated.any()


def test_per_env_models_match_stepping_each_model_alone():
    task = hepi.make("rigid-sliding", 4, seed=0, shapes=("triangle", "star"))
    task.reset()
    acts = random_actions(task, 3, seed=5)
    start_q, start_v = task.qpos.copy(), task.qvel.copy()
    ctrls = []
    for a in acts:
        task.step(a)
        ctrls.append(task.ctrl.copy())
    for i in range(task.num_envs):
        m = task.models[i]
        d = mujoco.MjData(m)
        d.qpos[:], d.qvel[:] = start_q[i], start_v[i]
        for c in ctrls:
            d.ctrl[:] = c[i]
            for _ in range(task.DECIMATION):
                mujoco.mj_step(m, d)
        np.testing.assert_array_equal(d.qpos, task.qpos[i])
    assert task.models[0] is task.models[1] and task.models[1] is not task.models[2]


def test_spec_without_physics_matches_task():
    spec = RigidSliding.make_spec(shapes=("triangle", "plus"))
    task = hepi.make("rigid-sliding", 2, shapes=("triangle", "plus"))
    assert spec == task.spec
    assert hepi.tasks.registry.spec("rigid-sliding", shapes=("triangle", "plus")) == spec
    assert spec.num_obj == 24 and spec.action_shape == (1, 2, 2)
