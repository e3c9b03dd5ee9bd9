"""docs/EXTENDING.md in code: a new task and a new model through the public hooks, registered, trained
for one iteration and evaluated from the checkpoint alone. Copy this file to start a task or a model.

PointReaching (2D): a point mass on two slide joints with velocity servos reaches a sampled target.
LinearPolicy: the mean action is a learned weighted sum of the actuator's vector features (so it
rotates with the scene), with the state-dependent std of the other policies.
"""

import mujoco
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from torch import Tensor, nn

import hepi
from hepi.graph import Graph, NodeSet
from hepi.nn import POLICIES, make_critic, make_policy
from hepi.nn.heads import INIT_STD, ContextualStd, GaussianPolicy
from hepi.nn.inputs import check_graph, masked
from hepi.rl import train_cli
from hepi.rl.checkpoint import load_policy
from hepi.rl.episodes import run_episodes
from hepi.rl.trainer import Trainer
from hepi.spec import TaskSpec
from hepi.tasks import registry
from hepi.tasks.base import BatchedTask

TYPE = ("type_obj", "type_act")
KV = 100.0  # N s/m, velocity-servo gain on the 1 kg point
SUCCESS_DIST = 0.05  # m


class PointReaching(BatchedTask):
    """Reach a target drawn in [-radius, radius]^2 (option ``radius``, m) with planar velocity commands."""

    NAME = "point-reaching"
    HORIZON = 20
    ACTION_SCALE = 2.0  # m/s at action 1
    REWARD_WEIGHTS = {"distance": (-1.0, -4.0)}
    OPTIONS = {**BatchedTask.OPTIONS, "radius": 0.3}
    SCENE_STATE = ("target",)  # drawn with the scene, not in MuJoCo's state: get_state / set_state copy it
    LENGTH_SCALE = 0.1  # m: offsets of order one for the networks

    @classmethod
    def check_options(cls, options):
        if not options["radius"] > 0:
            raise ValueError(f"radius must be > 0 (m), got {options['radius']!r}")

    @classmethod
    def make_spec(cls, **options) -> TaskSpec:
        cls.resolve_options(**options)  # the spec may depend on the options; here it does not
        return TaskSpec(
            name=cls.NAME,
            dim=2,
            grid="circle",
            action_shape=(1, 1, 2),
            num_obj=1,
            num_act=1,
            num_critic=1,
            obj_vec=("pos", "d_target"),
            obj_scalar=TYPE,
            act_vec=("pos", "vel"),
            act_scalar=TYPE,
            critic_vec=("pos", "vel"),
            critic_scalar=TYPE,
            obj_edges="complete",
            horizon=cls.HORIZON,
            dt=cls.env_dt(),
            length_scale=cls.LENGTH_SCALE,
        )

    def build_models(self) -> list[mujoco.MjModel]:
        xml = f"""<mujoco><option timestep="{self.PHYSICS_DT}" integrator="implicitfast" gravity="0 0 0"/>
<worldbody><body name="point"><joint name="x" type="slide" axis="1 0 0"/>
<joint name="y" type="slide" axis="0 1 0"/><geom type="sphere" size="0.05" mass="1"/></body>
<body name="target" mocap="true"><geom type="sphere" size="0.05" contype="0" conaffinity="0"/></body>
</worldbody><actuator><velocity joint="x" kv="{KV}"/><velocity joint="y" kv="{KV}"/></actuator></mujoco>"""
        return [mujoco.MjModel.from_xml_string(xml)] * self.num_envs

    def setup(self) -> None:
        self.target = np.zeros((self.num_envs, 2))
        self.mocap_pos = self.batch.bind("mocap_pos")

    def sample_scenes(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        r = self.options["radius"]
        self.qpos[ids] = rng.uniform(-r, r, (len(ids), 2))
        self.qvel[ids] = 0.0
        self.target[ids] = rng.uniform(-r, r, (len(ids), 2))
        self.restore_scene()

    def restore_scene(self) -> None:
        self.mocap_pos[:, 0, :2] = self.target  # the ghost follows the target array

    def apply_action(self, action: np.ndarray) -> None:
        self.ctrl[:] = action[:, 0, 0, :2]

    def observe(self) -> Graph:
        B = self.num_envs
        pos, rel, vel = (np.zeros((B, 1, 3), dtype=np.float32) for _ in range(3))
        pos[:, 0, :2], rel[:, 0, :2], vel[:, 0, :2] = self.qpos, self.qpos - self.target, self.qvel
        t = torch.from_numpy
        ones = torch.ones(B, 1, dtype=torch.bool)
        obj_type, act_type = torch.zeros(B, 1, 2), torch.zeros(B, 1, 2)
        obj_type[..., 0], act_type[..., 1] = 1.0, 1.0  # one-hot node types
        obj = NodeSet(t(pos), t(np.stack([rel, -rel], 2)), obj_type, ones)
        act = NodeSet(t(pos), t(np.stack([rel, vel], 2)), act_type, ones)
        return Graph(obj, act, act, {"obj->obj": None, "act->act": None, "obj->act": None})

    def reward_terms(self, action: np.ndarray, prev_action: np.ndarray) -> dict[str, np.ndarray]:
        return {"distance": np.linalg.norm(self.qpos - self.target, axis=1)}

    def success(self) -> np.ndarray:
        return np.linalg.norm(self.qpos - self.target, axis=1) < SUCCESS_DIST


class LinearPolicy(GaussianPolicy):
    """mean[a, n] = sum_v weight[n, v] vec[a, v]: an equivariant readout of the actuator's vectors."""

    def __init__(self, spec: TaskSpec, init_std: float = INIT_STD):
        super().__init__(spec)
        _, n_vec, dim = spec.action_shape
        self.weight = nn.Parameter(torch.zeros(n_vec, len(spec.act_vec)))
        self.std = ContextualStd(len(spec.act_vec), n_vec, dim, init_std)

    def mean_std(self, graph: Graph) -> tuple[Tensor, Tensor]:
        """-> mean, std: [B, A, n_vec, dim] each."""
        check_graph(graph, self.spec, self.weight)
        vec = masked(graph.act).vec[..., : self.spec.dim]  # [B, A, V, dim]
        mean = torch.einsum("nv,bavd->band", self.weight, vec)
        return mean, self.std(vec.norm(dim=-1))  # the std reads invariants only


@pytest.fixture
def registered(monkeypatch):
    """The task and the model registered by name (as hepi/tasks/registry.py and hepi/nn/factory.py do)."""
    monkeypatch.setitem(registry._TASKS, PointReaching.NAME, f"{__name__}:PointReaching")
    monkeypatch.setitem(POLICIES, "linear", (f"{__name__}:LinearPolicy", {}))


def _scripted_episode(task, obs: Graph) -> tuple[Tensor, Tensor]:
    """One episode heading for the target, v = -5 (p - target) clamped -> (rewards [T, B], success [B])."""
    rewards = []
    for _ in range(task.HORIZON):
        action = (-5.0 / task.ACTION_SCALE * obs.act.vec[:, :, :1, :2]).clamp(-1.0, 1.0)
        obs, reward, terminated, truncated, info = task.step(action)
        rewards.append(reward)
    assert bool(truncated.all()) and not terminated.any()  # the time limit
    return torch.stack(rewards), info["success"]


def test_the_task_runs_through_its_hooks(registered):
    task = hepi.make("point-reaching", 16, seed=0, radius=0.2)
    assert task.spec == registry.spec("point-reaching", radius=0.2) and task.dt == task.spec.dt
    with pytest.raises(ValueError, match="radius"):
        hepi.make("point-reaching", 2, radius=-1.0)
    obs = task.reset()
    state = task.get_state()
    rewards, success = _scripted_episode(task, obs)
    assert success.float().mean() > 0.9  # the task is solvable through its action interface
    replay, _ = _scripted_episode(task, task.set_state(state))
    assert torch.equal(rewards, replay)  # the scenes (target included: SCENE_STATE) replay exactly


def test_the_model_serves_the_task_and_every_policy_reads_it(registered):
    task = hepi.make("point-reaching", 4, seed=0)
    obs = task.reset()
    for name in ("linear", "hepi", "gnn"):
        assert make_policy(name, task)(obs).mean.shape == (4, *task.action_shape)
    assert make_critic(task)(obs).shape == (4,)


def test_train_then_evaluate_from_the_checkpoint(registered, tmp_path):
    overrides = [
        "preset=cpu",
        "task.id=point-reaching",
        "num_envs=4",
        "rollout_steps=20",
        "epochs=1",
        "minibatch_size=40",
        "total_frames=80",
        "eval.num_envs=4",
        "eval.every=0",
        "tensorboard=false",
    ]
    with initialize_config_dir(config_dir=str(train_cli.CONFIG_DIR), version_base="1.3"):
        cfg = OmegaConf.to_container(compose("config", overrides=overrides), resolve=True)
    cfg["model"] = {"name": "linear", "options": {}}  # what configs/model/linear.yaml would hold
    scalars = Trainer(cfg, run_dir=tmp_path, progress=False).train()
    run = load_policy(tmp_path)
    assert (run.task_id, run.frames) == ("point-reaching", 80)
    task = hepi.make(run.task_id, 4, seed=cfg["eval"]["seed"], **run.task_options)
    result = run_episodes(task, run.act)
    assert result["return_mean"] == scalars["eval/return_mean"]  # the same fixed scenes, the same policy
