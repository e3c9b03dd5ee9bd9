"""hepi: geometry-aware RL for manipulation of varying shapes and deformable objects.

    env = hepi.make("rigid-sliding", num_envs=64, seed=0)
    obs = env.reset()
    obs, reward, terminated, truncated, info = env.step(action)

Gymnasium ids ``hepi/<TaskName>-v0`` are registered once Gymnasium is imported (hepi.gym).
"""

from hepi.gym import register_on_import
from hepi.tasks.registry import list_tasks, make

__all__ = ["make", "list_tasks"]
__version__ = "0.1.0"

register_on_import()
