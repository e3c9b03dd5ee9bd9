"""The contract every registered task keeps (``hepi.list_tasks()``): made by ``hepi.make``, it resets
and steps under zero and random actions, its observation fits ``task.spec`` (every node set's
shapes and feature counts, the edges, z = 0 in 2D), two tasks of one seed give identical
observations and rewards, and a bad action is refused. A new task in the registry is checked here
without an entry (docs/ARCHITECTURE.md, "Add a task")."""

import numpy as np
import pytest
import torch

import hepi
from hepi.graph import EDGE_TYPES, Graph
from hepi.tasks import registry

TASKS = hepi.list_tasks()
NUM_ENVS = 3


def random_actions(task, steps: int, seed: int, scale: float = 1.0) -> list[torch.Tensor]:
    """``steps`` uniform actions in [-scale, scale], [num_envs, *action_shape] float32."""
    g = torch.Generator().manual_seed(seed)
    shape = (task.num_envs, *task.action_shape)
    return [scale * (torch.rand(shape, generator=g) * 2 - 1) for _ in range(steps)]


def fields(obs: Graph) -> dict[str, torch.Tensor]:
    """Every tensor of an observation by name (node set fields and edges)."""
    out = {f"{s}.{f}": getattr(getattr(obs, s), f) for s in ("obj", "act", "critic")
           for f in ("pos", "vec", "scalar", "mask")}
    out.update({f"edges[{k}]": v for k, v in obs.edges.items() if v is not None})
    return out


def assert_fits_spec(obs: Graph, task) -> None:
    """``obs`` of ``task`` has the spec's node counts, feature counts, dtypes and edges."""
    spec, B = task.spec, task.num_envs
    counts = {"obj": spec.num_obj, "act": spec.num_act, "critic": spec.num_critic}
    for name, n in counts.items():
        nodes = getattr(obs, name)
        n_vec, n_scalar = len(getattr(spec, f"{name}_vec")), len(getattr(spec, f"{name}_scalar"))
        assert tuple(nodes.pos.shape) == (B, n, 3), name
        assert tuple(nodes.vec.shape) == (B, n, n_vec, 3), (name, getattr(spec, f"{name}_vec"))
        assert tuple(nodes.scalar.shape) == (B, n, n_scalar), (name, getattr(spec, f"{name}_scalar"))
        assert tuple(nodes.mask.shape) == (B, n) and nodes.mask.dtype == torch.bool, name
        assert nodes.mask.any(dim=1).all(), f"{name}: every env has a real node"
        for field in ("pos", "vec", "scalar"):
            tensor = getattr(nodes, field)
            assert tensor.dtype == torch.float32 and torch.isfinite(tensor).all(), f"{name}.{field}"
        if spec.dim == 2:
            assert torch.all(nodes.pos[..., 2] == 0) and torch.all(nodes.vec[..., 2] == 0), name
    assert set(obs.edges) == set(EDGE_TYPES)
    assert obs.edges["act->act"] is None and obs.edges["obj->act"] is None
    edges = obs.edges["obj->obj"]
    if spec.obj_edges == "complete":
        assert edges is None
    else:
        assert edges.dtype == torch.long and tuple(edges.shape) == (B, spec.num_obj, spec.knn_k)
        assert edges.min() >= 0 and edges.max() < spec.num_obj
        senders_real = obs.obj.mask.gather(1, edges.flatten(1)).view_as(edges)
        assert senders_real[obs.obj.mask].all(), "a real node's neighbours are real nodes"


@pytest.fixture(scope="module", params=TASKS)
def task(request):
    return hepi.make(request.param, NUM_ENVS, seed=0)


def test_the_spec_without_physics_is_the_task_spec(task):
    assert registry.spec(task.NAME) == task.spec
    assert task.spec.name == task.NAME and task.action_shape == task.spec.action_shape
    assert task.spec.horizon == task.HORIZON and task.spec.dt == task.dt


def test_reset_and_steps_under_zero_and_random_actions_fit_the_spec(task):
    assert_fits_spec(task.reset(), task)
    zero = torch.zeros(task.num_envs, *task.action_shape)
    actions = [zero, zero.double(), *random_actions(task, 3, seed=0), *random_actions(task, 2, 1, scale=5.0)]
    for t, action in enumerate(actions, start=1):  # float64 accepted, beyond [-1, 1] clamped
        obs, reward, terminated, truncated, info = task.step(action)
        assert_fits_spec(obs, task)
        assert reward.shape == (task.num_envs,) and reward.dtype == torch.float32
        assert torch.isfinite(reward).all()
        for flag in (terminated, truncated):  # no early end; the horizon is still ahead
            assert flag.shape == (task.num_envs,) and flag.dtype == torch.bool and not flag.any()
        assert info["episode_step"] == t and isinstance(info["instabilities"], int)
        assert info["success"].shape == (task.num_envs,) and info["success"].dtype == torch.bool
        assert set(info["reward_terms"]) == set(task.REWARD_WEIGHTS)
        for name, term in info["reward_terms"].items():
            assert term.shape == (task.num_envs,) and torch.isfinite(term).all() and (term >= 0).all(), name


def test_same_seed_same_observations_and_rewards_other_seed_other_scenes(task):
    acts = random_actions(task, 4, seed=2)
    runs = []
    for seed in (5, 5, 6):
        other = hepi.make(task.NAME, NUM_ENVS, seed=seed)
        obs = [other.reset()]
        rewards = []
        for a in acts:
            o, r, *_ = other.step(a)
            obs.append(o)
            rewards.append(r)
        runs.append((obs, torch.stack(rewards)))
    (obs_a, rew_a), (obs_b, rew_b), (obs_c, _) = runs
    assert torch.equal(rew_a, rew_b)
    for a, b in zip(obs_a, obs_b, strict=True):
        fa, fb = fields(a), fields(b)
        assert fa.keys() == fb.keys() and all(torch.equal(fa[k], fb[k]) for k in fa), task.NAME
    assert not torch.equal(obs_a[0].critic.pos, obs_c[0].critic.pos)


@pytest.mark.parametrize("bad, message", [
    (lambda t: torch.zeros(t.num_envs + 1, *t.action_shape), "shape"),
    (lambda t: torch.zeros(t.num_envs, *t.action_shape[:-1], t.action_shape[-1] + 1), "shape"),
    (lambda t: torch.zeros(t.num_envs, *t.action_shape)[..., 0], "shape"),
    (lambda t: torch.zeros(t.num_envs, *t.action_shape, dtype=torch.int64), "dtype"),
    (lambda t: torch.zeros(t.num_envs, *t.action_shape, dtype=torch.float16), "dtype"),
    (lambda t: torch.full((t.num_envs, *t.action_shape), float("nan")), "NaN"),
    (lambda t: torch.zeros(t.num_envs, *t.action_shape).index_fill_(0, torch.tensor([1]), torch.inf), "inf"),
    (lambda t: np.zeros((t.num_envs, *t.action_shape), dtype=np.float32), "torch.Tensor"),
], ids=["envs", "dim", "rank", "int64", "float16", "nan", "inf", "numpy"])
def test_a_bad_action_is_refused(task, bad, message):
    task.reset()
    state = task.get_state()
    with pytest.raises((ValueError, TypeError), match=message):
        task.step(bad(task))
    after = task.get_state()  # refused before anything moved
    assert after["episode_step"] == state["episode_step"]
    assert np.array_equal(after["physics"], state["physics"])
