"""Symmetries of the policies: exact where the maths is exact, bounded where the grid approximates."""

import math

import pytest
import torch

from hepi.graph import Graph, NodeSet
from hepi.nn import POLICIES, make_policy
from hepi.nn.synthetic import SPECS, random_graph

EQUIVARIANT = [n for n in ("hepi", "hepi-attention", "vn-local", "empn", "empn-attention") if n in POLICIES]
NON_EQUIVARIANT = [n for n in ("transformer", "gnn", "heterognn") if n in POLICIES]
TASKS_2D = ("rigid-sliding", "rope-closing")
TASKS_3D = ("rigid-insertion", "rigid-insertion-two-agents", "cloth-hanging")
B = 4


pytestmark = pytest.mark.usefixtures("one_thread")


def _map_nodes(graph: Graph, fn) -> Graph:
    return Graph(*(fn(getattr(graph, s)) for s in ("obj", "act", "critic")), dict(graph.edges))


def _transform(graph: Graph, R: torch.Tensor, t: torch.Tensor) -> Graph:
    """Rotate positions and vectors by R [3, 3], then translate positions by t [3]."""
    return _map_nodes(graph, lambda n: NodeSet(n.pos @ R.T + t, n.vec @ R.T, n.scalar, n.mask))


def _rot_z(angle: float) -> torch.Tensor:
    c, s = math.cos(angle), math.sin(angle)
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float64)


def _rot_3d(g: torch.Generator) -> torch.Tensor:
    q, r = torch.linalg.qr(torch.randn(3, 3, generator=g, dtype=torch.float64))
    q = q * torch.sign(torch.diagonal(r))
    return q * torch.det(q)  # proper rotation


def _setup(name: str, task: str, seed: int = 0, dtype: torch.dtype = torch.float64, **options):
    torch.manual_seed(seed)
    spec = SPECS[task]
    policy = make_policy(name, spec, **options).to(dtype)
    graph = _map_nodes(random_graph(spec, B, seed=seed), lambda n: NodeSet(
        n.pos.to(dtype), n.vec.to(dtype), n.scalar.to(dtype), n.mask))
    return spec, policy, graph


def _rotate_action(mean: torch.Tensor, R: torch.Tensor) -> torch.Tensor:
    d = mean.shape[-1]
    return mean @ R[:d, :d].T


@pytest.mark.parametrize("name", EQUIVARIANT + NON_EQUIVARIANT)
@pytest.mark.parametrize("task", ("rigid-sliding", "rigid-insertion-two-agents"))
def test_translation_invariance(name, task):
    spec, policy, graph = _setup(name, task)
    t = torch.tensor([3.0, -2.0, 1.5 if spec.dim == 3 else 0.0], dtype=torch.float64)
    m0, s0 = policy.mean_std(graph)
    m1, s1 = policy.mean_std(_transform(graph, torch.eye(3, dtype=torch.float64), t))
    assert m0.abs().max() > 1e-6
    torch.testing.assert_close(m1, m0, atol=1e-9, rtol=1e-7)
    torch.testing.assert_close(s1, s0, atol=1e-9, rtol=1e-7)


def _permute_obj(graph: Graph, perm: torch.Tensor) -> Graph:
    """New object node i is old node perm[i] (same permutation in every sample), edges remapped."""
    inv = torch.argsort(perm)
    o = graph.obj
    obj = NodeSet(o.pos[:, perm], o.vec[:, perm], o.scalar[:, perm], o.mask[:, perm])
    edges = dict(graph.edges)
    if edges["obj->obj"] is not None:
        edges["obj->obj"] = inv[edges["obj->obj"][:, perm]]
    return Graph(obj, graph.act, graph.critic, edges)


@pytest.mark.parametrize("name", EQUIVARIANT + NON_EQUIVARIANT)
@pytest.mark.parametrize("task", ("rigid-sliding", "cloth-hanging"))
def test_object_permutation_changes_nothing(name, task):
    spec, policy, graph = _setup(name, task)
    perm = torch.randperm(spec.num_obj, generator=torch.Generator().manual_seed(1))
    m0, s0 = policy.mean_std(graph)
    m1, s1 = policy.mean_std(_permute_obj(graph, perm))
    torch.testing.assert_close(m1, m0, atol=1e-9, rtol=1e-7)
    torch.testing.assert_close(s1, s0, atol=1e-9, rtol=1e-7)


@pytest.mark.parametrize("name", EQUIVARIANT + NON_EQUIVARIANT)
@pytest.mark.parametrize("task", ("rigid-sliding", "rigid-insertion"))
def test_padded_nodes_change_nothing(name, task):
    spec, policy, graph = _setup(name, task)
    o = graph.obj
    pad = ~o.mask
    assert pad.any()
    garbage = NodeSet(
        torch.where(pad[..., None], 1e6 * torch.randn_like(o.pos), o.pos),
        torch.where(pad[..., None, None], torch.full_like(o.vec, float("nan")), o.vec),
        torch.where(pad[..., None], -1e6 * torch.rand_like(o.scalar), o.scalar),
        o.mask,
    )
    m0, s0 = policy.mean_std(graph)
    m1, s1 = policy.mean_std(Graph(garbage, graph.act, graph.critic, graph.edges))
    torch.testing.assert_close(m1, m0, atol=1e-9, rtol=1e-7)
    torch.testing.assert_close(s1, s0, atol=1e-9, rtol=1e-7)


@pytest.mark.parametrize("name", EQUIVARIANT)
@pytest.mark.parametrize("task", TASKS_2D)
@pytest.mark.parametrize("steps", (1, 5))
def test_2d_rotation_by_grid_steps_is_exact(name, task, steps):
    spec, policy, graph = _setup(name, task, ori_dim=8)
    R = _rot_z(2 * math.pi * steps / 8)
    t = torch.tensor([0.7, -0.3, 0.0], dtype=torch.float64)
    m0, s0 = policy.mean_std(graph)
    m1, s1 = policy.mean_std(_transform(graph, R, t))
    assert m0.abs().max() > 1e-6
    torch.testing.assert_close(m1, _rotate_action(m0, R), atol=1e-9, rtol=1e-7)
    torch.testing.assert_close(s1, s0, atol=1e-9, rtol=1e-7)


@pytest.mark.parametrize("name", EQUIVARIANT)
@pytest.mark.parametrize(("task", "handed"), [(t, None) for t in TASKS_3D] + [("rigid-insertion", False)])
def test_3d_rotating_inputs_and_grid_together_is_exact(name, task, handed):
    """Any rotation for the sphere and for unhanded models; about z for the handed hemisphere models."""
    spec, policy, graph = _setup(name, task, handed=handed)
    R = _rot_3d(torch.Generator().manual_seed(3)) if spec.grid == "sphere" or handed is False else _rot_z(2.3)
    t = torch.tensor([0.5, 1.0, -2.0], dtype=torch.float64)
    m0, s0 = policy.mean_std(graph)
    policy.grid.copy_(policy.grid @ R.T)
    m1, s1 = policy.mean_std(_transform(graph, R, t))
    assert m0.abs().max() > 1e-6
    torch.testing.assert_close(m1, _rotate_action(m0, R), atol=1e-9, rtol=1e-7)
    torch.testing.assert_close(s1, s0, atol=1e-9, rtol=1e-7)


def rotation_error(name: str, task: str, ori_dim: int | None = None, num_rotations: int = 8,
                   seed: int = 0) -> float:
    """Mean over random rotations (fixed grid) of |f(R g) - R f(g)| / |f(g)|, per sample.

    Rotations of the grid's symmetry: about z for the circle and the upper hemisphere (which only
    rotations about z map onto itself), any 3D rotation for the sphere.
    """
    options = {} if ori_dim is None else {"ori_dim": ori_dim}
    spec, policy, graph = _setup(name, task, seed=seed, dtype=torch.float32, **options)
    g = torch.Generator().manual_seed(seed + 100)
    with torch.no_grad():
        m0, _ = policy.mean_std(graph)
    errors = []
    for _ in range(num_rotations):
        R = _rot_3d(g) if spec.grid == "sphere" else _rot_z(float(torch.rand((), generator=g)) * 2 * math.pi)
        R = R.float()
        with torch.no_grad():
            m1, _ = policy.mean_std(_transform(graph, R, torch.zeros(3)))
        diff = (m1 - _rotate_action(m0, R)).flatten(1).norm(dim=1)
        errors.append((diff / m0.flatten(1).norm(dim=1)).mean())
    return float(torch.stack(errors).mean())


@pytest.mark.parametrize("task", ("rigid-sliding", "rigid-insertion", "cloth-hanging"))
def test_random_rotation_error_is_bounded_and_falls_with_ori_dim(task):
    errors = [rotation_error("hepi", task, n) for n in (8, 16, 24)]
    assert errors[0] > errors[1] > errors[2], errors
    assert errors[0] < 0.5, errors


@pytest.mark.parametrize("name", NON_EQUIVARIANT)
@pytest.mark.parametrize("task", ("rigid-sliding", "rigid-insertion"))
def test_non_equivariant_baselines_fail_the_rotation_test(name, task):
    error = rotation_error(name, task)
    assert error > 0.5
    assert error > 3 * rotation_error("hepi", task, 16)


@pytest.mark.parametrize("name", ("hepi", "hepi-attention", "empn"))
def test_bfloat16_precision_stays_close_to_float32_and_approximately_equivariant(name):
    """Mixed precision: the action mean within bf16 round-off of float32, symmetries to that level."""
    spec, policy32, graph = _setup(name, "rigid-sliding", dtype=torch.float32, ori_dim=8)
    _, policy16, _ = _setup(name, "rigid-sliding", dtype=torch.float32, ori_dim=8, precision="bfloat16")
    m32, s32 = policy32.mean_std(graph)
    m16, s16 = policy16.mean_std(graph)
    assert m16.dtype == s16.dtype == torch.float32
    rel = ((m16 - m32).norm() / m32.norm()).item()
    assert 0 < rel < 3e-2  # not bit-equal: the bf16 path really ran
    assert ((s16 - s32).norm() / s32.norm()).item() < 3e-2
    R = _rot_z(2 * math.pi * 3 / 8).float()
    m_rot, _ = policy16.mean_std(_transform(graph, R, torch.tensor([0.4, -0.2, 0.0])))
    assert ((m_rot - _rotate_action(m16, R)).norm() / m16.norm()).item() < 3e-2


@pytest.mark.parametrize("name", ("hepi", "empn"))
def test_only_the_handed_hemisphere_models_tell_a_scene_from_its_mirror_image(name):
    """A mirror in a vertical plane, applied to inputs and grid: exact for (rel . o, |rel_perp|, o . o'),
    which carry no handedness; the handed invariant (o x rel) . z changes sign and the action with it."""
    M = torch.diag(torch.tensor([-1.0, 1.0, 1.0], dtype=torch.float64))
    t = torch.tensor([0.2, -0.4, 0.1], dtype=torch.float64)
    gaps = {}
    for handed in (False, True):
        _, policy, graph = _setup(name, "rigid-insertion", handed=handed)
        with torch.no_grad():
            m0, _ = policy.mean_std(graph)
            policy.grid.copy_(policy.grid @ M.T)
            m1, _ = policy.mean_std(_transform(graph, M, t))
        gaps[handed] = float((m1 - _rotate_action(m0, M)).abs().max() / m0.abs().max())
    assert gaps[False] < 1e-9, gaps
    assert gaps[True] > 1e-3, gaps
