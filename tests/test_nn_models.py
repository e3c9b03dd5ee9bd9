"""Every policy builds and runs on every task's graph sizes (synthetic graphs), trains every parameter,
rejects bad input; on the registered tasks' real observations: tests/test_contract_models.py."""

import pytest
import torch

from hepi.graph import Graph, NodeSet
from hepi.nn import POLICIES, make_critic, make_policy
from hepi.nn.heads import INIT_STD
from hepi.nn.synthetic import SPECS, high_res, random_graph

NAMES = list(POLICIES)


pytestmark = pytest.mark.usefixtures("one_thread")


def test_the_factory_knows_every_model_of_the_paper():
    assert set(NAMES) == {"hepi", "empn", "transformer", "gnn", "heterognn", "hepi-attention",
                          "empn-attention", "vn-local"}


def _check_model(name, spec, graph):
    torch.manual_seed(0)
    policy = make_policy(name, spec)
    dist = policy(graph)
    B = graph.batch_size
    assert dist.mean.shape == (B, *spec.action_shape)
    assert dist.variance.shape == (B, *spec.action_shape)
    torch.testing.assert_close(dist.stddev, torch.full_like(dist.stddev, INIT_STD))
    assert torch.isfinite(dist.mean).all() and dist.mean.abs().max() > 1e-6
    target = torch.randn(B, *spec.action_shape, generator=torch.Generator().manual_seed(1))
    dist.log_prob(target).sum().backward()
    dead = [n for n, p in policy.named_parameters() if p.grad is None or p.grad.abs().sum() == 0]
    assert not dead, dead


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("task", sorted(SPECS))
def test_every_model_runs_on_every_task_and_trains_every_parameter(name, task):
    spec = SPECS[task]
    _check_model(name, spec, random_graph(spec, 3))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("task", ["rigid-sliding", "rigid-insertion", "cloth-hanging"])
def test_every_model_runs_under_bfloat16_autocast(name, task):
    """The trainer's autocast option: bfloat16 outputs within bfloat16 rounding of float32, gradients."""
    spec, graph = SPECS[task], random_graph(SPECS[task], 4)
    torch.manual_seed(0)
    policy = make_policy(name, spec)
    reference, _ = policy.mean_std(graph)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        mean, std = policy.mean_std(graph)
    assert mean.dtype == torch.bfloat16
    err = (mean.float() - reference).abs().max() / reference.abs().max()
    assert err < 0.05, f"{name}: relative difference {err:.3f} to float32"
    target = torch.randn(mean.shape, generator=torch.Generator().manual_seed(1))
    (((target - mean.float()) / std.float()) ** 2 + std.float().log()).sum().backward()
    grads = [p.grad for p in policy.parameters() if p.requires_grad]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)


@pytest.mark.parametrize("name", NAMES)
def test_every_model_runs_on_high_resolution_rigid_graphs(name):
    spec = high_res(SPECS["rigid-pushing"], 2000)
    _check_model(name, spec, random_graph(spec, 2, min_real=1000))


def test_mean_std_matches_the_distribution_and_depends_on_the_state():
    spec = SPECS["rigid-insertion-two-agents"]
    policy = make_policy("hepi", spec)
    with torch.no_grad():
        policy.std.linear.weight.normal_()
    graph = random_graph(spec, 5)
    mean, std = policy.mean_std(graph)
    dist = policy(graph)
    torch.testing.assert_close(dist.mean, mean)
    torch.testing.assert_close(dist.variance, std**2)
    assert std[:, :, :, 0].std() > 1e-3  # contextual: differs between states and actuators
    torch.testing.assert_close(std[..., 0], std[..., 2])  # isotropic per output vector
    assert mean[0].sub(mean[1]).abs().max() > 1e-4


@pytest.mark.parametrize("name", ("hepi", "empn", "gnn"))
def test_k_option_rebuilds_knn_and_changes_the_output(name):
    spec = SPECS["rope-closing"]
    graph = random_graph(spec, 2)
    torch.manual_seed(0)
    default = make_policy(name, spec).mean_std(graph)[0]
    torch.manual_seed(0)
    same = make_policy(name, spec, k=spec.knn_k).mean_std(graph)[0]
    torch.manual_seed(0)
    wider = make_policy(name, spec, k=8).mean_std(graph)[0]
    torch.testing.assert_close(same, default)
    assert (wider - default).abs().max() > 1e-6


@pytest.mark.parametrize("name", ("transformer", "gnn", "heterognn"))
def test_mean_init_scales_the_initial_mean_and_leaves_the_default_as_is(name):
    spec = SPECS["rigid-insertion"]
    graph = random_graph(spec, 3)
    torch.manual_seed(0)
    plain = make_policy(name, spec)
    torch.manual_seed(0)
    default = make_policy(name, spec, mean_init=1.0)
    torch.manual_seed(0)
    small = make_policy(name, spec, mean_init=0.01)
    for a, b in zip(plain.state_dict().values(), default.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)  # the default draws the same weights
    with torch.no_grad():
        plain.mean.bias.zero_()
        reference = plain.mean_std(graph)[0]  # the same layers, the bias removed
        torch.testing.assert_close(small.mean_std(graph)[0], 0.01 * reference)
    assert reference.abs().max() > 1e-2
    with pytest.raises(ValueError, match="mean_init"):
        make_policy(name, spec, mean_init=0.0)


@pytest.mark.parametrize("layers", (1, 3))
def test_num_layers_option(layers):
    spec = SPECS["rigid-sliding"]
    graph = random_graph(spec, 2)
    for name in ("hepi", "empn", "transformer", "gnn", "heterognn"):
        policy = make_policy(name, spec, num_layers=layers)
        assert policy(graph).mean.shape == (2, *spec.action_shape)
    hepi = make_policy("hepi", spec, num_layers=layers)
    assert len(hepi.obj_layers) == layers - 1


def test_unknown_names_and_options_are_rejected():
    spec = SPECS["rigid-sliding"]
    with pytest.raises(ValueError, match="choose one of: hepi, hepi-attention"):
        make_policy("resnet", spec)
    with pytest.raises(ValueError, match="unknown option.*ori_dim"):
        make_policy("transformer", spec, ori_dim=16)
    with pytest.raises(ValueError, match="task"):
        make_policy("hepi", object())
    with pytest.raises(ValueError, match="unknown option"):
        make_critic(spec, ori_dim=8)
    with pytest.raises(ValueError, match="precision: unknown value 'fp16'; allowed: float32, bfloat16"):
        make_policy("hepi", spec, precision="fp16")


def test_a_spec_the_models_cannot_serve_is_rejected():
    from dataclasses import replace

    spec = SPECS["rigid-sliding"]
    with pytest.raises(ValueError, match="spec.grid"):
        make_policy("hepi", replace(spec, grid="sphere"))
    with pytest.raises(ValueError, match="spec.action_shape"):
        make_policy("gnn", replace(spec, action_shape=(1, 2, 3)))
    with pytest.raises(ValueError, match="spec.dim"):
        make_policy("transformer", replace(spec, dim=4))


def _with(graph: Graph, node_set: str, **fields) -> Graph:
    nodes = getattr(graph, node_set)
    new = NodeSet(**{f: fields.get(f, getattr(nodes, f)) for f in ("pos", "vec", "scalar", "mask")})
    sets = {s: getattr(graph, s) for s in ("obj", "act", "critic")} | {node_set: new}
    return Graph(**sets, edges=graph.edges)


@pytest.mark.parametrize("name", NAMES)
def test_bad_input_names_the_field(name):
    spec = SPECS["rigid-sliding"]
    policy = make_policy(name, spec)
    g = random_graph(spec, 2)
    cases = [
        (_with(g, "obj", vec=g.obj.vec[:, :, :1]), r"graph\.obj\.vec.*obj_vec"),
        (_with(g, "act", scalar=g.act.scalar[..., :-1]), r"graph\.act\.scalar.*act_scalar"),
        (_with(g, "obj", pos=g.obj.pos[..., :2]), r"graph\.obj\.pos"),
        (_with(g, "obj", mask=g.obj.mask.float()), r"graph\.obj\.mask.*bool"),
        (_with(g, "act", vec=g.act.vec.double()), r"graph\.act\.vec.*dtype"),
        (_with(g, "obj", pos=g.obj.pos.to("meta")), r"graph\.obj\.pos.*device"),
        (Graph(g.obj, None, g.critic, g.edges), r"graph\.act: missing"),
        (_with(g, "act", vec=g.act.vec[:1], pos=g.act.pos[:1], scalar=g.act.scalar[:1], mask=g.act.mask[:1]),
         r"graph\.act.*batch size"),
    ]
    if name not in ("transformer",):
        cases.append((Graph(g.obj, g.act, g.critic, {}), r'graph\.edges\["obj->obj"\]'))
    for graph, pattern in cases:
        with pytest.raises(ValueError, match=pattern):
            policy(graph)
