"""The observation graph's whole-structure helpers: index, apply, tensors."""

import pytest
import torch

from hepi import graph
from hepi.graph import NodeSet
from hepi.nn.synthetic import SPECS, random_graph


def test_apply_maps_every_tensor_and_keeps_missing_edges():
    graph = random_graph(SPECS["rigid-sliding"], batch=4)
    doubled = graph.apply(lambda t: t * 2)
    for name in ("obj", "act", "critic"):
        for field in ("pos", "vec", "scalar"):
            torch.testing.assert_close(getattr(getattr(doubled, name), field),
                                       2 * getattr(getattr(graph, name), field))
    assert doubled.edges["act->act"] is None and doubled.edges["obj->act"] is None
    torch.testing.assert_close(doubled.edges["obj->obj"], 2 * graph.edges["obj->obj"])


def test_tensors_lists_node_sets_then_present_edges_in_order():
    graph = random_graph(SPECS["rigid-sliding"], batch=4)
    tensors = graph.tensors()
    assert len(tensors) == 3 * len(NodeSet.__dataclass_fields__) + 1  # one edge set is not None
    assert tensors[0] is graph.obj.pos and tensors[-1] is graph.edges["obj->obj"]
    part = graph.index(slice(1, 3))
    assert [t.shape[0] for t in part.tensors()] == [2] * len(tensors)
    torch.testing.assert_close(part.tensors()[0], graph.obj.pos[1:3])


@pytest.mark.parametrize("block", [graph.KNN_BLOCK, 64, 7])  # one block, rows of one sample, a few rows
@pytest.mark.parametrize(("num_nodes", "real", "k"),
                         [(30, 30, 3), (30, 19, 4), (5, 3, 3), (6, 1, 2), (1, 1, 3)])
def test_knn_matches_brute_force_distances(monkeypatch, block, num_nodes, real, k):
    monkeypatch.setattr(graph, "KNN_BLOCK", block)
    gen = torch.Generator().manual_seed(num_nodes * 10 + real)
    pos = torch.randn(4, num_nodes, 3, generator=gen)
    mask = torch.zeros(4, num_nodes, dtype=torch.bool)
    mask[:, :real] = True
    mask[1, max(1, real - 2):] = False  # a sample with fewer real nodes
    idx = graph.knn(pos, mask, k)
    assert idx.shape == (4, num_nodes, k) and idx.dtype == torch.long
    # independent: float64 distance matrix, padded senders and self excluded, sorted
    dist = torch.cdist(pos.double(), pos.double())
    dist = dist.masked_fill(~mask[:, None, :] | torch.eye(num_nodes, dtype=torch.bool), float("inf"))
    own = torch.arange(num_nodes)[None, :, None]
    for b in range(4):
        n_real = int(mask[b].sum())
        for i in range(num_nodes):
            row = idx[b, i]
            if not mask[b, i]:
                assert torch.all(row == i)  # padded receivers point at themselves
                continue
            m = min(k, n_real - 1)  # real neighbours there are
            want = dist[b, i].sort().values[:m]
            torch.testing.assert_close(dist[b, i, row[:m]].sort().values, want)
            assert torch.all(row[m:] == own[0, i, 0])  # surplus slots point at the node itself
