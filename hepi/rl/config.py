"""The training configuration: every key of ``hepi train``, its type, default and meaning, once.

Hydra composes ``configs/`` on top of :class:`TrainConfig` (registered as the schema
``hepi_schema``), so a misspelt key or a value of the wrong type is refused by name before a run
starts; :func:`validated` adds the bounds a type cannot say (``metadata``: ``min`` / ``gt`` /
``max``). The YAML files hold only what a preset, task, model or algorithm changes. In Python:

    cfg = validated({"task": {"id": "rope-closing"}, "num_envs": 16})  # the rest from the defaults
    Trainer(cfg, run_dir="runs/mine")

The options of a task, model, critic and algorithm are open mappings here: the task, model factory
and objective check them against their own signatures (one line naming the allowed options).
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
from dataclasses import dataclass, field
from typing import Any

from omegaconf import OmegaConf

SCHEMA = "hepi_schema"  # its name in Hydra's ConfigStore (the first entry of configs/config.yaml)


# Key roles (``metadata["role"]``), from which the command line derives its key lists:
# "runtime": how a run executes and for how long, not what it learns (a resumed sweep job may take
# the sweep's value; not part of an experiment's run directory names); "selector": which sweep
# runs and where it is written (not part of run directory names either).
RUNTIME, SELECTOR = {"role": "runtime"}, {"role": "selector"}


def _positive(default, **meta):
    return field(default=default, metadata={"min": 1, **meta})


def keys_with_role(role: str) -> tuple[str, ...]:
    """The top-level keys of TrainConfig whose ``role`` is ``role``, in schema order."""
    return tuple(f.name for f in dataclasses.fields(TrainConfig) if f.metadata.get("role") == role)


@dataclass
class TaskConfig:
    id: str = "rigid-sliding"
    """Task id, one of ``hepi.list_tasks()``."""
    options: dict[str, Any] = field(default_factory=dict)
    """Task options (docs/TASKS.md): features, shapes, yaw_rule, hanger_orientation, ..."""


@dataclass
class ModelConfig:
    name: str = "hepi"
    """Policy name, one of ``hepi.nn.POLICIES``."""
    options: dict[str, Any] = field(default_factory=dict)
    """Policy options: ori_dim, hidden, k, num_layers, widening, degree, heads, vn_k, init_std,
    precision, handed (where the model has them; hepi.nn.make_policy)."""


@dataclass
class TrustRegionConfig:
    mean_bound: float = field(default=0.05, metadata={"gt": 0})
    """TRPL's bound on the mean part of the divergence per state."""
    cov_bound: float = field(default=0.001, metadata={"gt": 0})
    """TRPL's bound on the covariance part."""
    coef: float = field(default=4.0, metadata={"min": 0})
    """Weight of the trust-region regression loss."""


@dataclass
class NormalizerConfig:
    floor: float = field(default=0.1, metadata={"gt": 0})
    """Lower bound of the running RMS of each vector feature."""
    noise_std: float = field(default=0.0, metadata={"min": 0})
    """Gaussian noise on normalized inputs in training (the paper's training noise)."""


@dataclass
class EvalConfig:
    every: int = field(default=10, metadata={"min": 0})
    """Iterations between evaluations (0: only at the end)."""
    num_envs: int = _positive(1000)
    """Fixed evaluation scenes (mean action, one episode each)."""
    seed: int = 1000003
    """Seed of the evaluation scenes (the same for every run)."""
    finalists: int = field(default=0, metadata={"min": 0})
    """Checkpoints of this many best evaluations kept (``finalists/``) and, when the run ends,
    scored with the final policy on ``final_num_envs`` scenes of ``final_seed``: the best becomes
    best.pt (hepi.rl.selection). 0: best.pt is the best evaluation's checkpoint."""
    final_num_envs: int = _positive(64)
    """Scenes of the final selection (one mean-action episode each)."""
    final_seed: int = 2000003
    """Seed of the final selection's scenes: neither the evaluations' nor ``hepi eval``'s."""


@dataclass
class TrainConfig:
    task: TaskConfig = field(default_factory=TaskConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    algo: dict[str, Any] = field(default_factory=lambda: {"name": "trpl"})
    """The policy objective: name (ppo | trpl) and its options (configs/algo/<name>.yaml)."""
    seed: int = 0
    """Seed of the networks, the training scenes and the action noise."""
    device: str = field(default="cpu", metadata=RUNTIME)
    """torch device of the networks and updates: cpu | cuda | cuda:N (observations go there once a step)."""
    autocast: bool = False
    """Networks' forward passes under torch.autocast in bfloat16 on ``device`` (mixed precision; the
    objectives stay float32/64). On the CPU the models' ``precision`` option is the faster way."""
    backend: str = "mujoco"
    """Physics: mujoco (MuJoCo's C engine on CPU threads) | mujoco-warp (MuJoCo Warp; the warp extra)."""
    warp_device: str | None = None
    """MuJoCo Warp's device (null: cuda:0 when Warp sees a GPU, else its cpu)."""
    threads: int | None = field(default=None, metadata={"min": 1, **RUNTIME})
    """torch CPU threads (null: torch's default)."""
    shards: int = _positive(1, **RUNTIME)
    """Minibatch updates in this many shards on worker threads (CPU)."""
    processes: int = _positive(1, **RUNTIME)
    """Minibatch updates and collection's policy and critic split over this many processes (CPU; 2
    on 2 cores: the trainer's and one worker, which shares the networks' parameters;
    hepi.rl.processes)."""
    keep_freed_memory: bool = field(default=True, metadata=RUNTIME)
    """glibc keeps freed memory for reuse: no page faults on large tensors (process-wide)."""
    num_envs: int = _positive(1000)
    """Parallel training environments."""
    rollout_steps: int = _positive(100)
    """Env steps per iteration and env (a multiple of the task's horizon)."""
    total_frames: int = _positive(20_000_000, **RUNTIME)
    """Env steps of all envs to train for."""
    max_minutes: float | None = field(default=None, metadata={"gt": 0, **RUNTIME})
    """Wall-clock budget of this invocation, training + evaluation (``resume=`` gets it afresh; a
    resumed sweep job's is its run's, summed over invocations); null: none. Checked at every env
    step and minibatch: an iteration it runs out in is dropped (the invocation's first completes)."""
    epochs: int = _positive(5)
    """Passes over each batch."""
    minibatch_size: int = _positive(1000)
    """Frames per gradient step (<= num_envs * rollout_steps)."""
    lr_actor: float = field(default=3.0e-4, metadata={"gt": 0})
    """Adam learning rate of the policy."""
    lr_critic: float = field(default=3.0e-4, metadata={"gt": 0})
    """Adam learning rate of the critic."""
    lr_anneal: bool = False
    """Decay both learning rates linearly to 0 over ``total_frames`` (CleanRL's ``anneal_lr``; a run
    that ``max_minutes`` ends first stops before they reach 0)."""
    adam_eps: float = field(default=1.0e-5, metadata={"gt": 0})
    """Adam's epsilon."""
    critic_coef: float = field(default=0.5, metadata={"gt": 0})
    """Weight of the value loss."""
    value_clip: float | None = field(default=0.2, metadata={"gt": 0})
    """Clip range of the value update around the old values (null: none)."""
    max_grad_norm: float | None = field(default=None, metadata={"gt": 0})
    """Gradient clipping by global norm (null: none)."""
    reward_scale: float = field(default=1.0, metadata={"gt": 0})
    """The learner's rewards are the task's times this (critic targets near 1; the same optimal
    policy); returns are logged and evaluated unscaled."""
    gamma: float = field(default=0.99, metadata={"gt": 0, "max": 1})
    """Discount factor."""
    lam: float = field(default=0.95, metadata={"min": 0, "max": 1})
    """GAE lambda."""
    trust_region: TrustRegionConfig = field(default_factory=TrustRegionConfig)
    """TRPL's per-task projection settings: configs/algo/trpl.yaml's mean_bound, cov_bound and
    trust_region_coef refer to them when the config is composed (from Python, set ``algo``'s own keys)."""
    critic: dict[str, Any] = field(default_factory=lambda: {"hidden": 64})
    """DeepSets critic options: hidden, z_features (hepi.nn.make_critic)."""
    normalizer: NormalizerConfig = field(default_factory=NormalizerConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    checkpoint_every: int = _positive(1)
    """Iterations between last.pt checkpoints."""
    tensorboard: bool = field(default=True, metadata=RUNTIME)
    """Write TensorBoard event files beside log.jsonl."""
    runs_root: str = field(default="runs", metadata=SELECTOR)
    """Where run directories go."""
    resume: str | None = None
    """A run directory to continue exactly."""
    experiment: Any = field(default=None, metadata=SELECTOR)
    """A paper experiment's sweep (configs/experiment/<name>.yaml; set by experiment=NAME)."""
    scale: str | None = field(default=None, metadata=SELECTOR)
    """An experiment's scale: smoke | cpu | paper (configs/scale/)."""
    ablation: str | None = field(default=None, metadata=SELECTOR)
    """The study of experiment=ablations."""


def _check_bounds(node: Any, cls: type, prefix: str = "") -> None:
    for f in dataclasses.fields(cls):
        value, name, sub = node[f.name], prefix + f.name, f.default_factory
        if isinstance(sub, type) and dataclasses.is_dataclass(sub):
            _check_bounds(value, sub, name + ".")
            continue
        if value is None or not f.metadata:
            continue
        low, above, high = f.metadata.get("min"), f.metadata.get("gt"), f.metadata.get("max")
        if (low is not None and value < low) or (above is not None and value <= above) or (
                high is not None and value > high):
            want = " and ".join(s for s in (
                f">= {low}" if low is not None else "", f"> {above}" if above is not None else "",
                f"<= {high}" if high is not None else "") if s)
            none = " (or null)" if "None" in str(f.type) else ""
            raise ValueError(f"{name} must be {want}{none}; got {value!r}")


def validated(cfg: Any) -> dict[str, Any]:
    """``cfg`` (a dict or DictConfig, possibly partial) merged onto the defaults, typed and bounded.

    Returns a plain dict with every key. Raises ValueError naming the first bad key.
    """
    if OmegaConf.is_config(cfg):
        cfg = OmegaConf.to_container(cfg, resolve=True)
    cfg = {k: v for k, v in cfg.items() if k != "hydra"}
    try:
        merged = OmegaConf.merge(OmegaConf.structured(TrainConfig), cfg)
    except Exception as e:  # omegaconf's ValidationError / ConfigKeyError: keep its one-line message
        raise ValueError(str(e).split("\n")[0]) from None
    out = OmegaConf.to_container(merged, resolve=True)
    _check_bounds(out, TrainConfig)
    return out


def key_docs() -> dict[str, str]:
    """Every key's docstring, by dotted name ("eval.every": "Iterations between ..."), in order."""
    tree = ast.parse(inspect.getsource(inspect.getmodule(TrainConfig)))
    classes = {c.name: c for c in tree.body if isinstance(c, ast.ClassDef)}

    def walk(cls: ast.ClassDef, prefix: str):
        for node, nxt in zip(cls.body, [*cls.body[1:], None], strict=True):
            if not isinstance(node, ast.AnnAssign):
                continue
            name, kind = prefix + node.target.id, ast.unparse(node.annotation)
            if kind in classes:
                yield from walk(classes[kind], name + ".")
            elif isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
                yield name, " ".join(nxt.value.value.split())

    return dict(walk(classes["TrainConfig"], ""))


def help_text(width: int = 100) -> str:
    """The keys and what they mean, for ``hepi train --help``."""
    docs = key_docs()
    pad = max(map(len, docs)) + 2
    return "\n".join(textwrap.fill(doc, width, initial_indent=f"  {key:<{pad}}",
                                   subsequent_indent=" " * (pad + 2)) for key, doc in docs.items())


def register() -> None:
    """Store the schema in Hydra's ConfigStore (configs/config.yaml lists it first)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name=SCHEMA, node=TrainConfig)
