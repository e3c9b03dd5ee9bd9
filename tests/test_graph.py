"""The observation graph's whole-structure helpers: index, apply, tensors."""

import torch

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
