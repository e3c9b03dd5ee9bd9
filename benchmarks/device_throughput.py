"""Frames/s per task, physics backend and env count: the env alone and the whole training loop.

For each task, backend ("mujoco": MuJoCo's C engine on every CPU core; "mujoco-warp": MuJoCo Warp on
``--warp-device``) and env count:
  env_fps    frames/s of ``task.step`` with random actions (physics, observation, reward), after
             a warm-up that compiles Warp's kernels and captures its CUDA graphs;
  train_fps  frames/s of whole iterations of ``hepi train preset=paper model=hepi`` (collection +
             the paper's minibatch epochs) with the networks on ``--device``, and the collection's
             share of the time.
Then HEPi forward+backward on 1000 graphs at the paper's config on ``--device`` (ms, median).
Writes JSON with the machine (GPU name included).

    python benchmarks/device_throughput.py --device cuda --sizes 1000 4096     # on a GPU machine
    python benchmarks/device_throughput.py --device cpu --sizes 8 --tasks rigid-sliding --epochs 1
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import mujoco
import torch

import hepi
from hepi.nn import make_policy
from hepi.nn.synthetic import random_graph
from hepi.rl.train_cli import compose_config
from hepi.rl.trainer import Trainer
from hepi.tasks.registry import spec as task_spec

TASKS = ("rigid-sliding", "rigid-insertion", "rope-closing", "cloth-hanging")
DEFAULT_OUT = Path(__file__).parent / "results" / "device_throughput.json"


def machine(device: torch.device) -> dict:
    info = {"platform": platform.platform(), "cpu_count": os.cpu_count(), "mujoco": mujoco.__version__,
            "torch": torch.__version__}
    if device.type == "cuda":
        info["gpu"] = torch.cuda.get_device_name(device)
    try:
        import warp

        info["warp"] = warp.__version__
    except ImportError:
        pass
    return info


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def env_fps(task_id: str, backend: str, num_envs: int, steps: int, warp_device: str) -> float:
    task = hepi.make(task_id, num_envs=num_envs, seed=0, backend=backend, warp_device=warp_device)
    task.reset()
    g = torch.Generator().manual_seed(0)
    actions = [torch.rand((num_envs, *task.action_shape), generator=g) * 2 - 1 for _ in range(steps + 2)]
    for a in actions[:2]:  # compile, capture
        task.step(a)
    start = time.perf_counter()
    for a in actions[2:]:
        task.step(a)
    return num_envs * steps / (time.perf_counter() - start)


def train_fps(task_id: str, backend: str, num_envs: int, device: torch.device, warp_device: str,
              iterations: int, epochs: int | None) -> dict[str, float]:
    cfg = compose_config(["preset=paper", f"task={task_id}", "model=hepi", f"num_envs={num_envs}",
                          f"device={device}", f"backend={backend}", f"warp_device={warp_device}",
                          "tensorboard=false", "eval.every=0"])
    frames = num_envs * cfg["rollout_steps"]
    cfg["minibatch_size"] = min(cfg["minibatch_size"], frames)
    if epochs:
        cfg["epochs"] = epochs
    trainer = Trainer(cfg, run_dir=None, progress=False)
    collect_s = update_s = 0.0
    for i in range(iterations + 1):  # the first iteration warms up (allocations, kernel builds)
        start = time.perf_counter()
        batch, _ = trainer.collect()
        _sync(device)
        collected = time.perf_counter()
        trainer.update(batch)
        _sync(device)
        if i:
            collect_s += collected - start
            update_s += time.perf_counter() - collected
    total = collect_s + update_s
    return {"train_fps": iterations * frames / total, "collect_fraction": collect_s / total,
            "frames_per_iteration": frames, "epochs": cfg["epochs"], "minibatch_size": cfg["minibatch_size"]}


def hepi_fwd_bwd_ms(device: torch.device, repeats: int = 5, graphs: int = 1000) -> dict[str, float]:
    """HEPi at the paper's config (the model's defaults) on rigid-sliding's graphs."""
    spec = task_spec("rigid-sliding")
    policy = make_policy("hepi", spec).to(device)
    graph = random_graph(spec, batch=graphs, seed=0).to(device)
    times = []
    for _ in range(repeats + 1):
        _sync(device)
        start = time.perf_counter()
        mean, std = policy.mean_std(graph)
        (mean.square().sum() + std.sum()).backward()
        _sync(device)
        times.append(time.perf_counter() - start)
    return {"graphs": graphs, "fwd_bwd_ms": 1000 * statistics.median(times[1:])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu",
                        help="torch device of the networks")
    parser.add_argument("--warp-device", default=None, help="MuJoCo Warp's device (default: cuda:0 with "
                        "--device cuda, else cpu)")
    parser.add_argument("--tasks", nargs="*", default=list(TASKS))
    parser.add_argument("--backends", nargs="*", default=["mujoco", "mujoco-warp"])
    parser.add_argument("--sizes", nargs="*", type=int, default=[1000, 4096])
    parser.add_argument("--steps", type=int, default=20, help="timed env steps per env measurement")
    parser.add_argument("--iterations", type=int, default=1,
                        help="timed training iterations (after a warm-up one)")
    parser.add_argument("--epochs", type=int, default=None, help="override the paper's epochs (shorter runs)")
    parser.add_argument("--train-sizes", nargs="*", type=int, default=None,
                        help="env counts of the training-loop measurement (default: --sizes; none: skip)")
    parser.add_argument("--train-backends", nargs="*", default=None,
                        help="backends of the training-loop measurement (default: --backends)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    device = torch.device(args.device)
    warp_device = args.warp_device or ("cuda:0" if device.type == "cuda" else "cpu")
    train_sizes = args.sizes if args.train_sizes is None else args.train_sizes
    train_backends = args.backends if args.train_backends is None else args.train_backends
    rows = []
    for task_id in args.tasks:
        for backend in args.backends:
            for n in args.sizes:
                row = {"task": task_id, "backend": backend, "num_envs": n,
                       "env_fps": env_fps(task_id, backend, n, args.steps, warp_device)}
                if n in train_sizes and backend in train_backends:
                    row.update(train_fps(task_id, backend, n, device, warp_device, args.iterations,
                                         args.epochs))
                rows.append(row)
                print(json.dumps(row), flush=True)
    result = {"machine": machine(device), "device": str(device), "warp_device": warp_device, "rows": rows,
              "hepi_paper_config": hepi_fwd_bwd_ms(device)}
    print(json.dumps(result["hepi_paper_config"]))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
