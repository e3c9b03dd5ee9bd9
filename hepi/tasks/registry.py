"""Task registry: ``make(task_id, num_envs, seed, **options)`` and ``list_tasks()``."""

from __future__ import annotations

import importlib

# task id -> "module:Class"; modules are imported lazily so that `import hepi` stays fast.
_TASKS: dict[str, str] = {
    "rigid-sliding": "hepi.tasks.rigid_sliding:RigidSliding",
    "rigid-pushing": "hepi.tasks.rigid_pushing:RigidPushing",
    "rigid-insertion": "hepi.tasks.rigid_insertion:RigidInsertion",
    "rigid-insertion-two-agents": "hepi.tasks.rigid_insertion_two_agents:RigidInsertionTwoAgents",
    "rope-closing": "hepi.tasks.rope_closing:RopeClosing",
    "rope-shaping": "hepi.tasks.rope_shaping:RopeShaping",
    "cloth-hanging": "hepi.tasks.cloth_hanging:ClothHanging",
}


def list_tasks() -> list[str]:
    """The ids of all tasks that can be built here."""
    return [t for t in _TASKS if _available(t)]


def _available(task_id: str) -> bool:
    module = _TASKS[task_id].split(":")[0]
    return importlib.util.find_spec(module) is not None


def task_class(task_id: str):
    if task_id not in _TASKS or not _available(task_id):
        raise ValueError(f"unknown task {task_id!r}; available tasks: {', '.join(list_tasks())}")
    module, cls = _TASKS[task_id].split(":")
    return getattr(importlib.import_module(module), cls)


def make(task_id: str, num_envs: int, seed: int = 0, **options):
    """Build ``num_envs`` batched environments of ``task_id`` on MuJoCo."""
    return task_class(task_id)(num_envs=num_envs, seed=seed, **options)


def spec(task_id: str, **options):
    """The task's :class:`~hepi.spec.TaskSpec` for the given options, without physics."""
    return task_class(task_id).make_spec(**options)
