"""The DeepSets critic: shapes, invariances, padding, and its Gram-matrix features."""

import math

import pytest
import torch

from hepi.graph import Graph, NodeSet
from hepi.nn import make_critic
from hepi.nn.critic import invariant_features
from hepi.nn.synthetic import SPECS, random_graph

pytestmark = pytest.mark.usefixtures("one_thread")


def _critic_graph(graph: Graph, critic: NodeSet) -> Graph:
    return Graph(graph.obj, graph.act, critic, graph.edges)


def _rotation(spec, g: torch.Generator) -> torch.Tensor:
    if spec.dim == 2:
        a = float(torch.rand((), generator=g)) * 2 * math.pi
        return torch.tensor([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0, 0, 1.0]])
    q, r = torch.linalg.qr(torch.randn(3, 3, generator=g))
    q = q * torch.sign(torch.diagonal(r))
    return q * torch.det(q)


@pytest.mark.parametrize("task", sorted(SPECS))
def test_values_shape_and_rotation_invariance(task):
    """2D tasks: rotations about z; 3D tasks: any rotation of SO(3) (Gram features are O(3)-invariant)."""
    spec = SPECS[task]
    torch.manual_seed(0)
    critic = make_critic(spec)
    graph = random_graph(spec, 6)
    c = graph.critic
    values = critic(graph)
    assert values.shape == (6,)
    g = torch.Generator().manual_seed(1)
    for _ in range(3):
        R = _rotation(spec, g)
        rotated = NodeSet(c.pos @ R.T + 5.0, c.vec @ R.T, c.scalar, c.mask)
        torch.testing.assert_close(critic(_critic_graph(graph, rotated)), values, atol=1e-5, rtol=1e-5)


def test_permutation_and_padding_change_nothing():
    spec = SPECS["cloth-hanging"]
    critic = make_critic(spec)
    graph = random_graph(spec, 5)
    c = graph.critic
    perm = torch.randperm(c.pos.shape[1], generator=torch.Generator().manual_seed(2))
    permuted = NodeSet(c.pos[:, perm], c.vec[:, perm], c.scalar[:, perm], c.mask[:, perm])
    pad = ~c.mask
    assert pad.any()
    garbage = NodeSet(c.pos, torch.where(pad[..., None, None], float("nan"), c.vec),
                      torch.where(pad[..., None], 1e6, c.scalar), c.mask)
    values = critic(graph)
    torch.testing.assert_close(critic(_critic_graph(graph, permuted)), values, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(critic(_critic_graph(graph, garbage)), values, atol=1e-6, rtol=1e-6)


def test_values_depend_on_the_state_and_gradients_reach_every_parameter():
    spec = SPECS["rigid-sliding"]
    critic = make_critic(spec)
    graph = random_graph(spec, 16)
    values = critic(graph)
    assert values.std() > 1e-4
    values.sum().backward()
    for name, p in critic.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name


def test_invariant_features_are_scalars_and_the_gram_matrix():
    scalar = torch.randn(2, 3, 4)
    vec = torch.randn(2, 3, 2, 3)
    feats = invariant_features(scalar, vec)
    expected = torch.cat([scalar, (vec[:, :, 0] ** 2).sum(-1, keepdim=True),
                          (vec[:, :, 0] * vec[:, :, 1]).sum(-1, keepdim=True),
                          (vec[:, :, 1] ** 2).sum(-1, keepdim=True)], dim=-1)
    torch.testing.assert_close(feats, expected)
    with_z = invariant_features(scalar, vec, z=True)
    torch.testing.assert_close(with_z[..., -2:], vec[..., 2])


def test_z_features_are_invariant_to_rotations_about_z_only():
    spec = SPECS["cloth-hanging"]
    critic = make_critic(spec, z_features=True)
    graph = random_graph(spec, 4)
    c = graph.critic
    values = critic(graph)
    a = 0.7
    Rz = torch.tensor([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0, 0, 1.0]])
    Rx = torch.tensor([[1.0, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    about_z = critic(_critic_graph(graph, NodeSet(c.pos, c.vec @ Rz.T, c.scalar, c.mask)))
    about_x = critic(_critic_graph(graph, NodeSet(c.pos, c.vec @ Rx.T, c.scalar, c.mask)))
    torch.testing.assert_close(about_z, values, atol=1e-5, rtol=1e-5)
    assert (about_x - values).abs().max() > 1e-4


def test_bad_critic_input_names_the_field():
    spec = SPECS["rigid-sliding"]
    critic = make_critic(spec)
    graph = random_graph(spec, 2)
    c = graph.critic
    wrong = NodeSet(c.pos, c.vec[:, :, :1], c.scalar, c.mask)
    with pytest.raises(ValueError, match=r"graph\.critic\.vec"):
        critic(_critic_graph(graph, wrong))
