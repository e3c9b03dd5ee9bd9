"""Policies and critics by name: ``make_policy(name, task, **options)``, ``make_critic(task, **options)``."""

from __future__ import annotations

import importlib
import inspect

from torch import nn

from hepi.spec import TaskSpec

# name -> ("module:Class", fixed options)
POLICIES: dict[str, tuple[str, dict]] = {
    "hepi": ("hepi.nn.hepi:HEPi", {}),
    "hepi-attention": ("hepi.nn.hepi:HEPi", {"heads": 2}),
    "vn-local": ("hepi.nn.hepi:HEPi", {"vn_k": 3}),
    "empn": ("hepi.nn.empn:EMPN", {}),
    "empn-attention": ("hepi.nn.empn:EMPN", {"heads": 2}),
    "transformer": ("hepi.nn.transformer:Transformer", {}),
    "gnn": ("hepi.nn.gnn:GNN", {}),
    "heterognn": ("hepi.nn.gnn:GNN", {"hetero": True}),
}


def task_spec(task) -> TaskSpec:
    """The TaskSpec of a task object (``task.spec``) or of a TaskSpec itself."""
    spec = task if isinstance(task, TaskSpec) else getattr(task, "spec", None)
    if not isinstance(spec, TaskSpec):
        raise ValueError(f"task: expected a task with .spec or a TaskSpec, got {type(task).__name__}")
    return spec


def _build(target: str, spec: TaskSpec, options: dict, what: str) -> nn.Module:
    module, cls_name = target.split(":")
    cls = getattr(importlib.import_module(module), cls_name)
    allowed = [p for p in inspect.signature(cls.__init__).parameters if p not in ("self", "spec")]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"{what}: unknown option(s) {', '.join(unknown)}; allowed: {', '.join(allowed)}")
    return cls(spec, **options)


def make_policy(name: str, task, **options) -> nn.Module:
    """Build the policy ``name`` for ``task`` (a task object or its TaskSpec).

    Names: see POLICIES. Options (where the model has them): ori_dim, hidden, k, num_layers,
    widening, degree, heads, vn_k, init_std, precision ("float32" or "bfloat16"), handed (3D).
    Returns a module:
    policy(graph) -> Distribution over [B, *spec.action_shape]; policy.mean_std(graph) -> (mean, std).
    """
    if name not in POLICIES:
        raise ValueError(f"model: unknown policy {name!r}; choose one of: {', '.join(POLICIES)}")
    target, fixed = POLICIES[name]
    return _build(target, task_spec(task), {**fixed, **options}, f"model {name!r}")


def make_critic(task, **options) -> nn.Module:
    """The DeepSets critic for ``task``: critic(graph) -> values [B]. Options: hidden, z_features."""
    return _build("hepi.nn.critic:DeepSetsCritic", task_spec(task), options, "critic")
