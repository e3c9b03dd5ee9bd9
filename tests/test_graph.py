"""The observation graph's whole-structure helpers: index, apply, tensors, kNN, per-object-count calls."""

from dataclasses import replace

import pytest
import torch

import hepi
from hepi import graph
from hepi.graph import NodeSet
from hepi.nn import make_policy
from hepi.nn.factory import POLICIES
from hepi.nn.synthetic import SPECS, random_graph
from hepi.rl.normalize import VecNormalizer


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


# blocks: one block, rows of one sample, a few rows; then the k-d tree at every size
@pytest.mark.parametrize(("block", "tree_nodes"),
                         [(graph.KNN_BLOCK, 10**9), (64, 10**9), (7, 10**9), (graph.KNN_BLOCK, 1)],
                         ids=["block", "rows", "few-rows", "tree"])
@pytest.mark.parametrize(("num_nodes", "real", "k", "grid"),
                         [(30, 30, 3, False), (30, 19, 4, False), (5, 3, 3, False), (6, 1, 2, False),
                          (1, 1, 3, False), (40, 40, 4, True)])  # grid: integer positions (ties, duplicates)
def test_knn_matches_brute_force_distances(monkeypatch, block, tree_nodes, num_nodes, real, k, grid):
    monkeypatch.setattr(graph, "KNN_BLOCK", block)
    monkeypatch.setattr(graph, "KNN_TREE_NODES", tree_nodes)
    gen = torch.Generator().manual_seed(num_nodes * 10 + real)
    pos = torch.randn(4, num_nodes, 3, generator=gen)
    if grid:
        pos = pos.round()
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


def _calls(fn):
    """fn, recording the object-node count of every graph it is called with in ``.counts``."""
    def wrapped(g):
        wrapped.counts.append(g.obj.mask.shape[1])
        return fn(g)
    wrapped.counts = []
    return wrapped


def test_by_obj_count_calls_once_per_count_with_the_padding_cut():
    task = hepi.make("rigid-pushing", num_envs=6, seed=0, resolution="high",
                     shapes=["diamond", "e-shape", "star"])
    obs = task.reset()
    counts = obs.obj.mask.sum(1)
    fn = _calls(lambda g: g.obj.pos[:, :1, :2] + g.obj.mask.sum(1)[:, None, None])  # [b, 1, 2]
    out = graph.by_obj_count(fn, obs)
    assert sorted(fn.counts) == sorted(counts.unique().tolist())  # one call per shape, each cut to its count
    torch.testing.assert_close(out[:, 0, 0] - obs.obj.pos[:, 0, 0], counts.float())  # back in sample order
    # below min_nodes, and where real nodes do not come first: one call on the whole graph
    for g, min_nodes in ((obs, 10**6), (obs.replace(obj=replace(obs.obj, mask=obs.obj.mask.flip(1))), 1)):
        fn.counts.clear()
        graph.by_obj_count(fn, g, min_nodes)
        assert fn.counts == [obs.obj.mask.shape[1]]


@pytest.mark.parametrize("model", sorted(POLICIES))
def test_by_obj_count_gives_every_policy_its_full_padded_output(model):
    torch.manual_seed(0)
    task = hepi.make("rigid-pushing", num_envs=4, seed=0, resolution="high", shapes=["diamond", "e-shape"])
    options = {"hidden": 8} | ({"ori_dim": 4} if model.startswith(("hepi", "empn", "vn")) else {})
    policy = make_policy(model, task, **options)
    obs = VecNormalizer.for_spec(task.spec)(task.reset())
    with torch.no_grad():
        full = policy.mean_std(obs)[0]
        grouped = graph.by_obj_count(lambda g: policy.mean_std(g)[0], obs)
    torch.testing.assert_close(grouped, full, rtol=1e-4, atol=1e-5 * float(full.abs().max()))
