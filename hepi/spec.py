"""What a network or trainer needs to know about a task, without its physics."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TaskSpec:
    """Static description of a task's observation graph and action.

    dim: spatial dimension the policy acts in (2: SE(2) tasks in the x-y plane, 3: SE(3)).
    grid: orientation grid the equivariant networks lift onto: "circle" (2D), "sphere" or
        "hemisphere" (3D, upper hemisphere for the insertion tasks).
    action_shape: (A, n_vec, dim) - per actuator, n_vec output vectors of size dim.
    *_vec / *_scalar: names of the vector / scalar features of each node set, in order.
    num_obj / num_act / num_critic: node counts after padding.
    obj_edges: "knn" (kNN of the current positions), "fixed" (indices given by the task, e.g. the
        rope's chain from its reset shape) or "complete"; knn_k the default k of the task.
    length_scale: the unit (m) every network measures edge offsets in: positions are divided by it
        before the geometry (a uniform scale, so every equivariance holds). It is the size of the
        task's local geometry (node spacing, object size), so that the polynomial basis sees offsets
        of order one at initialization rather than a few hundredths.
    """

    name: str
    dim: int
    grid: str
    action_shape: tuple[int, int, int]
    num_obj: int
    num_act: int
    num_critic: int
    obj_vec: tuple[str, ...]
    obj_scalar: tuple[str, ...]
    act_vec: tuple[str, ...]
    act_scalar: tuple[str, ...]
    critic_vec: tuple[str, ...]
    critic_scalar: tuple[str, ...]
    obj_edges: str = "knn"
    knn_k: int = 3
    horizon: int = 100
    dt: float = 0.04
    length_scale: float = 1.0
