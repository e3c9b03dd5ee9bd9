"""hepi: geometry-aware RL for manipulation of varying shapes and deformable objects.

    env = hepi.make("rigid-sliding", num_envs=64, seed=0)
    obs = env.reset()
    obs, reward, terminated, truncated, info = env.step(action)

Gymnasium ids ``hepi/<TaskName>-v0`` are registered once Gymnasium is imported (hepi.gym).
"""

from hepi.gym import register_on_import
from hepi.tasks.registry import list_tasks, make

__all__ = ["make", "list_tasks", "make_torchrl"]
__version__ = "0.1.0"


def make_torchrl(task_id: str, num_envs: int, seed: int = 0, **options):
    """``num_envs`` envs of ``task_id`` as one batched TorchRL ``EnvBase`` (hepi.torchrl; needs torchrl)."""
    from hepi.torchrl import HepiTorchRLEnv

    return HepiTorchRLEnv(task_id, num_envs, seed, **options)


register_on_import()
