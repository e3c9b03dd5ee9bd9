"""Gymnasium environments of every task: ids ``hepi/<TaskName>-v0`` (``hepi/RigidSliding-v0``, ...).

    import gymnasium, hepi
    env = gymnasium.make("hepi/RigidSliding-v0", obs_mode="flat")            # one env
    envs = gymnasium.make_vec("hepi/RopeClosing-v0", num_envs=64)           # one batched task of 64

``import hepi`` registers the ids when Gymnasium is imported (now if it already is, else by a hook
that runs once Gymnasium's import finishes), so ``import hepi`` never imports Gymnasium itself.
The environments live in :mod:`hepi.gym.env`, their spaces in :mod:`hepi.gym.spaces`.
"""

from __future__ import annotations

import importlib.util
import sys

from hepi.tasks.registry import list_tasks

NAMESPACE = "hepi"


def env_id(task_id: str) -> str:
    """The Gymnasium id of a task: "rigid-sliding" -> "hepi/RigidSliding-v0"."""
    return f"{NAMESPACE}/{''.join(part.capitalize() for part in task_id.split('-'))}-v0"


def register_envs() -> None:
    """Register every task with Gymnasium (single env: hepi.gym.env:HepiEnv; make_vec: HepiVectorEnv)."""
    import gymnasium

    for task in list_tasks():
        if env_id(task) not in gymnasium.registry:
            gymnasium.register(env_id(task), entry_point="hepi.gym.env:HepiEnv",
                               vector_entry_point="hepi.gym.env:HepiVectorEnv", kwargs={"task": task})


class _RegisterAfterImport:
    """A sys.meta_path finder (duck-typed: importlib.abc costs an import) that finds nothing itself:
    it wraps the loader of ``gymnasium`` so that register_envs runs right after Gymnasium's own
    import, then leaves sys.meta_path."""

    def find_spec(self, name, path, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.loader is not None and hasattr(spec.loader, "exec_module"):
            exec_module = spec.loader.exec_module

            def exec_and_register(module) -> None:
                exec_module(module)
                register_envs()

            spec.loader.exec_module = exec_and_register
        return spec


def register_on_import() -> None:
    """Register now if Gymnasium is imported, else once it is (nothing if it is not installed)."""
    if "gymnasium" in sys.modules:
        register_envs()
    elif importlib.util.find_spec("gymnasium") is not None:
        if not any(isinstance(f, _RegisterAfterImport) for f in sys.meta_path):
            sys.meta_path.insert(0, _RegisterAfterImport())
