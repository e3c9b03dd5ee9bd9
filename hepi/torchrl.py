"""TorchRL over a batched task: ``HepiTorchRLEnv`` (``hepi.make_torchrl``), an ``EnvBase`` of
batch size [num_envs] whose observation is the graph as a TensorDict, and ``actor`` / ``value``,
which wrap a hepi policy and critic as TensorDict modules for collectors and losses.

Observation keys: ("obj" | "act" | "critic", "pos" | "vec" | "scalar" | "mask") with the NodeSet
shapes [B, N, ...], ("edges", "obj->obj") [B, N, K] long (unless complete) and "success" [B, 1].
Action: "action" [B, A, n_vec, dim] in [-1, 1]. Reward, done, terminated, truncated: [B, 1].

All envs share one episode clock: at the horizon every env is done at once; the step's "next"
holds the episodes' last observation and the reset that follows (a collector's, on the done envs)
returns the new episodes, which the task already started (no second reset). A reset of only some
envs is possible only then (or after a blow-up truncated them); ``set_seed(s)`` makes the next
reset give the scenes of ``hepi.make(task, num_envs, seed=s).reset()``.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from torch import Tensor, nn
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase
from torchrl.modules import IndependentNormal, ProbabilisticActor, ValueOperator

from hepi.graph import EDGE_TYPES, Graph, NodeSet
from hepi.tasks.registry import make

NODE_SETS = ("obj", "act", "critic")
FIELDS = ("pos", "vec", "scalar", "mask")


class HepiTorchRLEnv(EnvBase):
    """``num_envs`` envs of ``task`` as one batched hepi task (``self.task``); keywords (nthread,
    backend, task options) go to ``hepi.make``."""

    def __init__(self, task: str, num_envs: int, seed: int = 0, **options):
        super().__init__(batch_size=torch.Size([num_envs]), device="cpu")
        self.task = make(task, num_envs, seed=seed, **options)
        self.task.keep_final_obs = True
        self.observation_spec = observation_spec(self.task.reset(), num_envs)
        self.action_spec = Bounded(-1.0, 1.0, (num_envs, *self.task.action_shape), dtype=torch.float32)
        self.reward_spec = Unbounded((num_envs, 1), dtype=torch.float32)
        self.done_spec = Composite({k: Categorical(2, (num_envs, 1), dtype=torch.bool)
                                    for k in ("done", "terminated", "truncated")}, shape=(num_envs,))
        self._seed: int | None = None  # for the next full reset (set_seed)
        self._next: Graph | None = None  # the new episodes' first obs after an auto-reset
        self._started = False

    def _set_seed(self, seed: int | None) -> None:
        self._seed, self._next = seed, None

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        partial = tensordict is not None and "_reset" in tensordict.keys() and not tensordict["_reset"].all()
        if self._next is not None:
            graph, self._next = self._next, None
        elif partial:
            raise ValueError("reset: hepi's envs share one episode clock; reset all envs at once "
                             "(only envs the last step ended can be reset alone)")
        elif self._seed is not None or not self._started:
            graph, self._seed = self.task.reset(self._seed), None
        else:
            graph = self.task.reset_episodes()
        self._started = True
        B = self.task.num_envs
        out = graph_tensordict(graph, torch.zeros(B, 1, dtype=torch.bool))
        for key in ("done", "terminated", "truncated"):
            out[key] = torch.zeros(B, 1, dtype=torch.bool)
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        graph, reward, terminated, truncated, info = self.task.step(tensordict["action"])
        done = terminated | truncated
        if done.any():
            self._next, graph = graph, self.task.final_obs
        out = graph_tensordict(graph, info["success"][:, None])
        out["reward"], out["done"] = reward[:, None], done[:, None]
        out["terminated"], out["truncated"] = terminated[:, None], truncated[:, None]
        return out


def observation_spec(graph: Graph, B: int) -> Composite:
    """The spec of :func:`graph_tensordict`'s output, shaped like ``graph``."""
    def nodes_spec(nodes: NodeSet) -> Composite:
        n = nodes.num_nodes
        specs = {f: Unbounded(getattr(nodes, f).shape, dtype=torch.float32) for f in ("pos", "vec", "scalar")}
        return Composite(**specs, mask=Binary(n, (B, n), dtype=torch.bool), shape=(B,))

    out = {name: nodes_spec(getattr(graph, name)) for name in NODE_SETS}
    edges = {k: Bounded(0, graph.obj.num_nodes - 1, v.shape, dtype=torch.int64)
             for k, v in graph.edges.items() if v is not None}
    if edges:
        out["edges"] = Composite(edges, shape=(B,))
    return Composite(out, success=Categorical(2, (B, 1), dtype=torch.bool), shape=(B,))


def graph_tensordict(graph: Graph, success: Tensor) -> TensorDict:
    """A Graph (and the success flags [B, 1]) as a TensorDict of batch size [B] (copies)."""
    source = {name: {f: getattr(getattr(graph, name), f).clone() for f in FIELDS} for name in NODE_SETS}
    edges = {k: v.clone() for k, v in graph.edges.items() if v is not None}
    if edges:
        source["edges"] = edges
    source["success"] = success
    return TensorDict(source, batch_size=[graph.batch_size])


def graph_keys(observation_spec: Composite) -> list[tuple[str, str]]:
    """The nested keys of the graph in an env's observation spec, in :class:`GraphModule`'s order."""
    keys = [(name, f) for name in NODE_SETS for f in FIELDS]
    if "edges" in observation_spec.keys():
        keys += [("edges", k) for k in EDGE_TYPES if k in observation_spec["edges"].keys()]
    return keys


class GraphModule(nn.Module):
    """``net.<method>(graph)`` on the Graph rebuilt from the tensors of :func:`graph_keys`
    (positional, as TensorDictModule passes them); ``value=True``: a [B] output as [B, 1]. Leading
    batch dims (a collector's [B, T]) are flattened into one for the network and restored after."""

    def __init__(self, net: nn.Module, keys: list[tuple[str, str]], method: str = "forward",
                 value: bool = False):
        super().__init__()
        self.net, self.method, self.value = net, method, value
        self.edge_keys = [k for _, k in keys[len(NODE_SETS) * len(FIELDS):]]

    def forward(self, *tensors: Tensor):
        n, lead = len(FIELDS), tensors[FIELDS.index("mask")].shape[:-1]  # obj.mask: [*lead, N]
        tensors = [t.reshape(-1, *t.shape[len(lead):]) for t in tensors]
        sets = [NodeSet(*tensors[i * n:(i + 1) * n]) for i in range(len(NODE_SETS))]
        given = dict(zip(self.edge_keys, tensors[len(NODE_SETS) * n:], strict=True))
        out = getattr(self.net, self.method)(Graph(*sets, {k: given.get(k) for k in EDGE_TYPES}))
        if self.value:
            return out.reshape(*lead, 1)
        return tuple(o.reshape(*lead, *o.shape[1:]) for o in out)


def actor(policy: nn.Module, env: HepiTorchRLEnv) -> ProbabilisticActor:
    """A hepi policy (``mean_std(graph)`` [B, A, n_vec, dim] each, hepi.nn) as TorchRL's
    ProbabilisticActor: "loc", "scale", "action" and its log-probability (a Gaussian over the
    whole action, the policy's own distribution)."""
    keys = graph_keys(env.observation_spec)
    module = TensorDictModule(GraphModule(policy, keys, "mean_std"), in_keys=keys, out_keys=["loc", "scale"])
    event_dim = len(env.task.action_shape)
    return ProbabilisticActor(module, in_keys=["loc", "scale"], spec=env.action_spec,
                              distribution_class=IndependentNormal,
                              distribution_kwargs={"event_dim": event_dim}, return_log_prob=True)


def value(critic: nn.Module, env: HepiTorchRLEnv) -> ValueOperator:
    """A hepi critic (``critic(graph)`` -> [B], hepi.nn) as TorchRL's ValueOperator ("state_value" [B, 1])."""
    keys = graph_keys(env.observation_spec)
    return ValueOperator(GraphModule(critic, keys, value=True), in_keys=keys)
