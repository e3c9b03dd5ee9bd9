"""Graph <-> PyTorch Geometric HeteroData (hepi.pyg): the edges are the neighbourhoods hepi's networks
build (make_neighbours), and the round trip gives every real node, mask and edge back exactly."""

import pytest
import torch
from torch_geometric.data import HeteroData

import hepi
from hepi.graph import Graph
from hepi.nn import make_policy
from hepi.nn.inputs import obj_edges
from hepi.nn.ponita import make_neighbours
from hepi.nn.synthetic import SPECS, random_graph


def hepi_edges(graph: Graph, k: int | None = None) -> dict[str, set]:
    """{edge key: {(sample, receiver, sender)}} of the valid slots of hepi's own neighbourhoods,
    as HEPi builds them (hepi.nn.hepi.HEPi.actuator_features)."""
    obj, act = graph.obj, graph.act
    nbrs = {"obj->obj": make_neighbours(obj.pos, obj.mask, obj.pos, obj.mask, obj_edges(graph, k), 0),
            "act->act": make_neighbours(act.pos, act.mask, act.pos, act.mask, None, 0),
            "obj->act": make_neighbours(obj.pos, obj.mask, act.pos, act.mask, graph.edges["obj->act"])}
    out = {}
    for key, nbr in nbrs.items():
        b, d, s = (nbr.valid > 0).nonzero(as_tuple=True)
        senders = s if nbr.idx is None else nbr.idx[b, d, s]
        out[key] = set(zip(b.tolist(), d.tolist(), senders.tolist(), strict=True))
    return out


def pyg_edges(data: HeteroData) -> dict[str, set]:
    """The same sets read from a HeteroData's edge_index, through each node's sample and slot."""
    out = {}
    for key in ("obj->obj", "act->act", "obj->act"):
        src, dst = key.split("->")
        senders, receivers = data[src, "to", dst].edge_index
        triples = zip(data[dst].batch[receivers].tolist(), data[dst].slot[receivers].tolist(),
                      data[src].slot[senders].tolist(), strict=True)
        out[key] = set(triples)
        assert len(out[key]) == senders.numel()  # no edge twice
    return out


def assert_round_trip(graph: Graph, back: Graph) -> None:
    for name in ("obj", "act", "critic"):
        a, b = getattr(graph, name), getattr(back, name)
        assert torch.equal(a.mask, b.mask)
        for field in ("pos", "vec", "scalar"):
            x, y = getattr(a, field), getattr(b, field)
            assert x.dtype == y.dtype and x.shape == y.shape
            assert torch.equal(x[a.mask], y[a.mask]), f"{name}.{field}"
            assert not y[~a.mask].any(), f"{name}.{field}: padded slots come back zero"
    assert graph.edges.keys() == back.edges.keys()
    for key, idx in graph.edges.items():
        assert (idx is None and back.edges[key] is None) or torch.equal(idx, back.edges[key]), key


@pytest.mark.parametrize("task", hepi.list_tasks())
def test_task_graphs_round_trip_and_keep_hepis_neighbourhoods(task):
    graph = hepi.make(task, 2, seed=3, nthread=1).reset()
    data = graph.to_pyg()
    assert isinstance(data, HeteroData) and data.batch_size == 2
    assert set(data.node_types) == {"obj", "act", "critic"}
    assert data["obj"].pos.shape[0] == int(graph.obj.mask.sum())
    assert hepi_edges(graph) == pyg_edges(data)
    assert_round_trip(graph, Graph.from_pyg(data))


def test_synthetic_padding_knn_rebuild_and_the_policy_reads_the_same_graph():
    spec = SPECS["rope-closing"]
    graph = random_graph(spec, batch=6, seed=1, min_real=2)  # some samples with fewer than k + 1 nodes
    graph.act.mask[0, 1] = False  # a padded actuator
    assert hepi_edges(graph) == pyg_edges(graph.to_pyg())
    assert hepi_edges(graph, k=5) == pyg_edges(graph.to_pyg(k=5))
    assert pyg_edges(graph.to_pyg(k=5))["obj->obj"] != pyg_edges(graph.to_pyg())["obj->obj"]
    back = Graph.from_pyg(graph.to_pyg())
    assert_round_trip(graph, back)
    policy = make_policy("hepi", spec)
    with torch.no_grad():
        for a, b in zip(policy.mean_std(graph), policy.mean_std(back), strict=True):
            assert torch.equal(a, b)
