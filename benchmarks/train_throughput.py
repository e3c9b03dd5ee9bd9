"""Frames per second of the whole training loop (collection + update), and its split, per setting.

Builds the real trainer of ``hepi train preset=cpu task=T model=M`` and times whole iterations
(collect ``num_envs x rollout_steps`` frames, then the minibatch epochs), alternating the settings
to compare iteration by iteration in one process (A B A B ...), so that the shared machine's load
falls on all of them alike. Each setting is a list of Hydra overrides on top of the preset; the
first is the reference, and the JSON reports each one's frames/s as a ratio to it.

    python benchmarks/train_throughput.py --task rigid-sliding --model hepi --iterations 4 \
        --setting "" --setting "epochs=1 minibatch_size=256"

``--with-eval`` also times one of the trainer's evaluations per iteration (its ``eval.num_envs``
fixed scenes) and reports frames/s with evaluation: each evaluation's seconds divided by
``eval.every``, the share of an evaluation a run spends per iteration, added to the iteration's.

``--capacity`` also measures what the host gives two processes at once, before and after the
settings: a fixed one-thread GEMM + GELU loop alone, then two copies side by side, and the same
for the update's own work (HEPi at the preset's size, forward + backward of 64 graphs: half a
minibatch, each update process's share); the ratio of their throughputs (2.0 on two free cores) is
the ceiling of any two-core setting in the same run (on a shared VM it varies with the neighbours).

Writes benchmarks/results/train_throughput-<task>-<model>.json.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

from hepi.rl.train_cli import compose_config
from hepi.rl.trainer import Trainer

OUT_DIR = Path(__file__).parent / "results"


PROBE = """
import time, torch
torch.set_num_threads(1)
a, w = torch.randn(8192, 64), torch.randn(64, 64)
start = time.perf_counter()
for _ in range(1500):
    torch.nn.functional.gelu(a @ w)
print(time.perf_counter() - start)
"""


# the update's own work: forward + backward of 64 graphs (half the sliding preset's minibatch, each
# of two update processes' share) of the model at the preset's size; argv: task, model, its options
MODEL_PROBE = """
import json, sys, time, torch
from hepi.nn import make_policy
from hepi.nn.synthetic import random_graph
from hepi.rl.memory import keep_freed_memory
from hepi.tasks.registry import spec
torch.set_num_threads(1)
keep_freed_memory()
task = spec(sys.argv[1])
policy = make_policy(sys.argv[2], task, **json.loads(sys.argv[3]))
graph = random_graph(task, 64, min_real=task.num_obj)
def step():
    mean, std = policy.mean_std(graph)
    (mean.square().sum() + std.sum()).backward()
step()
start = time.perf_counter()
for _ in range(20):
    step()
print(time.perf_counter() - start)
"""


def parallel_capacity(cfg: dict) -> dict[str, float]:
    """Per probe (a GEMM + GELU loop; forward + backward of 64 graphs of the model of ``cfg``, a
    trainer's config, on its task): seconds alone and of two copies at once (the slower), and the
    throughput ratio."""
    model = [cfg["task"]["id"], cfg["model"]["name"], json.dumps(cfg["model"]["options"])]

    def run(code: str, n: int) -> float:
        procs = [subprocess.Popen([sys.executable, "-c", code, *model], stdout=subprocess.PIPE, text=True)
                 for _ in range(n)]
        return max(float(p.communicate()[0]) for p in procs)

    out = {}
    for name, code in (("", PROBE), ("model_", MODEL_PROBE)):
        alone, together = run(code, 1), run(code, 2)
        out.update({f"{name}alone_s": alone, f"{name}two_at_once_s": together,
                    f"{name}ratio": 2 * alone / together})
    return out


def make_trainer(task: str, model: str, overrides: list[str]) -> Trainer:
    preset = ["preset=cpu", f"task={task}", f"model={model}", "tensorboard=false"]
    return Trainer(compose_config([*preset, *overrides]), run_dir=None, progress=False)


def time_iteration(trainer: Trainer, with_eval: bool = False) -> dict[str, float]:
    """One collection + update (+ one evaluation): seconds of each and the frames."""
    start = time.perf_counter()
    batch, _ = trainer.collect()
    collected = time.perf_counter()
    trainer.update(batch)
    done = time.perf_counter()
    out = {"collect_s": collected - start, "update_s": done - collected, "frames": batch.size}
    if with_eval:
        trainer.evaluate()
        out["eval_s"] = time.perf_counter() - done
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="rigid-sliding")
    parser.add_argument("--model", default="hepi")
    parser.add_argument("--iterations", type=int, default=4, help="timed iterations per setting")
    parser.add_argument("--setting", action="append", default=None,
                        help='space-separated overrides of one setting ("" = the preset); repeatable')
    parser.add_argument("--with-eval", action="store_true",
                        help="also time one evaluation per iteration (counted as 1/eval.every of it)")
    parser.add_argument("--capacity", action="store_true",
                        help="also measure the host's two-process capacity, before and after")
    parser.add_argument("--out", type=Path, default=None,
                        help="JSON path (default benchmarks/results/train_throughput-<task>-<model>.json)")
    args = parser.parse_args()
    settings = args.setting or [""]
    if any(o.startswith("threads=") for s in settings for o in s.split()):
        parser.error("threads= is process-wide (each trainer sets it when built): compare thread counts "
                     "in separate runs; shards=N is per trainer")
    trainers = [make_trainer(args.task, args.model, s.split()) for s in settings]
    capacity = [parallel_capacity(trainers[0].cfg)] if args.capacity else []
    for t in trainers:  # warm-up: first-call allocations and kernel builds
        time_iteration(t, args.with_eval)
    times: list[list[dict[str, float]]] = [[] for _ in settings]
    for _ in range(args.iterations):
        for i, t in enumerate(trainers):
            times[i].append(time_iteration(t, args.with_eval))
    if args.capacity:
        capacity.append(parallel_capacity(trainers[0].cfg))
        print("host capacity, two processes against one (before, after): GEMM probe "
              + ", ".join(f"x{c['ratio']:.2f}" for c in capacity) + "; the model's half minibatch "
              + ", ".join(f"x{c['model_ratio']:.2f}" for c in capacity))
    rows = []
    for setting, ts, trainer in zip(settings, times, trainers, strict=True):
        fps = [x["frames"] / (x["collect_s"] + x["update_s"]) for x in ts]
        collect = sum(x["collect_s"] for x in ts) / sum(x["collect_s"] + x["update_s"] for x in ts)
        rows.append({"setting": setting or "(preset)", "fps_median": statistics.median(fps), "fps": fps,
                     "collect_fraction": collect, "frames_per_iteration": ts[0]["frames"],
                     "collect_s_median": statistics.median(x["collect_s"] for x in ts),
                     "update_s_median": statistics.median(x["update_s"] for x in ts)})
        if args.with_eval:
            every = trainer.cfg["eval"]["every"]
            fps_eval = [x["frames"] / (x["collect_s"] + x["update_s"] + x["eval_s"] / every) for x in ts]
            rows[-1].update(eval_every=every, eval_s_median=statistics.median(x["eval_s"] for x in ts),
                            fps_with_eval_median=statistics.median(fps_eval))
    for row in rows:
        row["fps_ratio"] = row["fps_median"] / rows[0]["fps_median"]
        line = (f"{row['setting']:40s} {row['fps_median']:8.0f} frames/s  x{row['fps_ratio']:.2f}  "
                f"collect {row['collect_fraction']:.0%} ({row['collect_s_median']:.2f} s; update "
                f"{row['update_s_median']:.2f} s)")
        if args.with_eval:
            row["fps_with_eval_ratio"] = row["fps_with_eval_median"] / rows[0]["fps_with_eval_median"]
            line += (f"  with evaluation {row['fps_with_eval_median']:.0f} frames/s "
                     f"x{row['fps_with_eval_ratio']:.2f} (evaluation {row['eval_s_median']:.2f} s "
                     f"every {row['eval_every']})")
        print(line)
    out = args.out or OUT_DIR / f"train_throughput-{args.task}-{args.model}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"task": args.task, "model": args.model, "iterations": args.iterations,
                               "settings": rows, "capacity": capacity}, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
