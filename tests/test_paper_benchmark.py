"""The paper's benchmark is the default: its node features, and nothing that solves a task from the
actuator node alone; aids only under features="assisted"."""

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

import hepi
from hepi.rl import train_cli
from hepi.tasks.registry import task_class

TYPE = ("type_obj", "type_act")
# Appendix B of the paper, in our names (docs/TASKS.md): obj "pos" is the node's position relative to
# the target, "d_target" the paper's distance (vector) to the target. Our additions that the paper's
# rules imply: sliding and insertion's "lever" (the heading yaw rule's reference vector, the role
# the position r plays in the paper's rule) and sliding's planar angular velocity as the scalar
# "yaw_rate"; insertion's angular velocity is the vector "ang_vel".
PAPER = {
    "rigid-sliding": {"obj_vec": ("pos", "d_target"), "act_vec": ("pos", "vel", "lever"),
                      "act_scalar": (*TYPE, "yaw_rate")},
    "rigid-pushing": {"obj_vec": ("pos", "d_target", "obj_vel"), "act_vec": ("pos", "vel"),
                      "act_scalar": TYPE},
    "rigid-insertion": {"obj_vec": ("pos", "d_target"), "act_vec": ("pos", "vel", "ang_vel", "lever"),
                        "act_scalar": TYPE},
    "rigid-insertion-two-agents": {"obj_vec": ("pos", "d_target"), "act_vec": ("pos", "vel"),
                                   "act_scalar": TYPE},
    "rope-closing": {"obj_vec": ("pos", "vel", "d_target"), "act_vec": ("pos", "vel"), "act_scalar": TYPE},
    "rope-shaping": {"obj_vec": ("pos", "vel", "d_target"), "act_vec": ("pos", "vel"), "act_scalar": TYPE},
    "cloth-hanging": {"obj_vec": ("pos", "vel", "d_target", "d_initial"), "act_vec": ("pos", "vel"),
                      "act_scalar": TYPE},
}


@pytest.mark.parametrize("task_id", sorted(PAPER))
def test_default_features_are_the_papers(task_id):
    spec = task_class(task_id).make_spec()
    for field, names in PAPER[task_id].items():
        assert getattr(spec, field) == names, field
    assert spec.obj_scalar == TYPE


def test_assisted_adds_the_aids_and_only_them():
    for task_id, aid in (("rigid-sliding", "goal_heading"), ("rigid-insertion", "goal_heading")):
        spec = task_class(task_id).make_spec(features="assisted")
        assert spec.act_vec == (*PAPER[task_id]["act_vec"], aid)
    cloth = task_class("cloth-hanging").make_spec(features="assisted")
    assert cloth.obj_vec == (*PAPER["cloth-hanging"]["obj_vec"], "hanger_axis")
    assert task_class("rope-closing").make_spec(features="assisted") == task_class("rope-closing").make_spec()


def test_unknown_features_value_names_the_valid_ones():
    with pytest.raises(ValueError, match=r"features 'aided' not valid.*\['paper', 'assisted'\]"):
        hepi.make("rigid-sliding", 1, features="aided")


def actuator_only_success(task, vector: str) -> float:
    """Success of v1 = -3 pos (to the target), v2 = the actuator's vector feature ``vector``: a
    controller that reads the actuator node alone, no object node."""
    obs = task.reset()
    names, dim = task.spec.act_vec, task.spec.dim
    for _ in range(task.HORIZON):
        act = obs.act.vec[:, 0]
        a = torch.zeros(task.num_envs, *task.action_shape)
        a[:, 0, 0] = (-3.0 * act[:, names.index("pos"), :dim]).clamp(-1, 1)
        v2 = act[:, names.index(vector), :dim]
        a[:, 0, 1] = v2 / v2.norm(dim=-1, keepdim=True).clamp_min(1e-6)
        obs, _, _, _, info = task.step(a)
    return info["success"].float().mean().item()


@pytest.mark.parametrize("task_id", ["rigid-sliding", "rigid-insertion"])
@pytest.mark.parametrize("rule", ["along", "heading"])
def test_no_actuator_only_controller_solves_the_default_task(task_id, rule):
    task = hepi.make(task_id, 200, seed=3, yaw_rule=rule)  # chance level is about 6%
    for vector in task.spec.act_vec:
        assert actuator_only_success(task, vector) <= 0.15, vector


def test_the_aid_does_solve_sliding_from_the_actuator_alone():
    """The control: with goal_heading on the actuator the same controller succeeds."""
    task = hepi.make("rigid-sliding", 40, seed=3, features="assisted", yaw_rule="heading")
    assert actuator_only_success(task, "goal_heading") >= 0.9


@pytest.mark.parametrize("task_id", sorted(PAPER))
def test_paper_preset_composes_with_the_paper_features(task_id):
    with initialize_config_dir(config_dir=str(train_cli.CONFIG_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["preset=paper", f"task={task_id}"])
    options = task_class(task_id).resolve_options(**(cfg.task.get("options") or {}))
    assert options["features"] == "paper"
    assert cfg.task.id == task_id


@pytest.mark.parametrize("task_id", ["rigid-sliding", "rigid-insertion"])
def test_cpu_preset_trains_on_the_full_shape_set(task_id):
    with initialize_config_dir(config_dir=str(train_cli.CONFIG_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["preset=cpu", f"task={task_id}"])
    cls = task_class(task_id)
    options = cls.resolve_options(**(cfg.task.get("options") or {}))
    assert options["features"] == "paper" and options["shapes"] == cls.SHAPE_SET
    assert np.isclose(cls.make_spec(**options).length_scale, 0.1)


CPU_BUDGETS = {"rigid-sliding": 60, "rigid-pushing": 90, "rigid-insertion": 90,  # minutes
               "rigid-insertion-two-agents": 90, "rope-closing": 90, "rope-shaping": 90, "cloth-hanging": 120}


@pytest.mark.parametrize("task_id", sorted(CPU_BUDGETS))
def test_every_cpu_preset_has_its_wall_clock_budget(task_id):
    with initialize_config_dir(config_dir=str(train_cli.CONFIG_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["preset=cpu", f"task={task_id}"])
    assert cfg.max_minutes == CPU_BUDGETS[task_id]
