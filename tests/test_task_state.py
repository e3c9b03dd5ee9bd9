"""The public scene interface: set_state(get_state()) replays bit-identically, across an episode's
automatic reset too, on the same task object and on a freshly made one."""

import numpy as np
import pytest
import torch

import hepi
from hepi.tasks.registry import list_tasks

SMALL = {"rigid-sliding": {"shapes": ("star", "plus")}, "rigid-pushing": {"shapes": ("star", "plus")},
         "rigid-insertion": {"shapes": ("star", "plus")},
         "rigid-insertion-two-agents": {"shapes": ("star", "plus")}}


def actions(task, n: int, seed: int) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return [torch.rand(task.num_envs, *task.action_shape, generator=g) * 2 - 1 for _ in range(n)]


def rollout(task, acts):
    out = []
    for a in acts:
        obs, reward, terminated, truncated, info = task.step(a)
        out.append((obs.obj.vec.clone(), obs.act.vec.clone(), obs.critic.vec.clone(), reward.clone(),
                    terminated.clone(), truncated.clone(), info["success"].clone()))
    return out


def assert_same(a, b):
    for step_a, step_b in zip(a, b, strict=True):
        for x, y in zip(step_a, step_b, strict=True):
            assert torch.equal(x, y)


@pytest.mark.parametrize("task_id", list_tasks())
def test_set_state_replays_bit_identically(task_id):
    opts = SMALL.get(task_id, {})
    task = hepi.make(task_id, 2, seed=7, nthread=1, **opts)
    task.reset()
    for a in actions(task, task.HORIZON - 2, 0):  # close to the horizon: the replay crosses a reset
        task.step(a)
    state = task.get_state()
    future = actions(task, 4, 1)
    first = rollout(task, future)
    task.set_state(state)
    assert_same(first, rollout(task, future))
    fresh = hepi.make(task_id, 2, seed=123, nthread=1, **opts)  # another seed: the state carries the RNG
    obs = fresh.set_state(state)
    assert isinstance(obs, hepi.graph.Graph)
    assert_same(first, rollout(fresh, future))


def test_get_state_is_a_copy():
    task = hepi.make("rigid-sliding", 2, seed=0, shapes="plus")
    task.reset()
    state = task.get_state()
    physics = state["physics"].copy()
    task.step(torch.ones(2, *task.action_shape))
    assert np.array_equal(state["physics"], physics)


def test_set_state_names_the_mismatch():
    task = hepi.make("rigid-sliding", 2, seed=0, shapes="plus")
    task.reset()
    state = task.get_state()
    with pytest.raises(ValueError, match="of task 'rigid-sliding', this task is 'rigid-pushing'"):
        hepi.make("rigid-pushing", 2, shapes="plus").set_state(state)
    with pytest.raises(ValueError, match="holds 2 envs, this task has 3"):
        hepi.make("rigid-sliding", 3, shapes="plus").set_state(state)
    with pytest.raises(ValueError, match=r"other task options \['shapes'\]"):
        hepi.make("rigid-sliding", 2, shapes="star").set_state(state)
    with pytest.raises(ValueError, match="a dict from task.get_state"):
        task.set_state({"qpos": 1})


def test_set_state_names_a_scene_array_of_the_wrong_shape():
    task = hepi.make("rigid-sliding", 2, seed=0, shapes="plus")
    task.reset()
    state = task.get_state()
    name = task.SCENE_STATE[0]
    broadcastable = {**state, "scene": {**state["scene"], name: state["scene"][name][:1]}}
    with pytest.raises(ValueError, match=f"{name} is shape \\(1,"):
        task.set_state(broadcastable)  # numpy would broadcast it over both envs
    with pytest.raises(ValueError, match=f"{name} is missing"):
        task.set_state({**state, "scene": {k: v for k, v in state["scene"].items() if k != name}})
    with pytest.raises(ValueError, match="prev_action is shape"):
        task.set_state({**state, "prev_action": state["prev_action"][0]})
