"""What one evaluation costs at low and high object resolution (the `robustness` experiment's grid).

Runs the evaluation a trained run gets (``hepi.rl.episodes.run_episodes``: one mean-action episode
on each of ``--scenes`` fixed scenes, with the evaluation noise, which adds a kNN per step) with
HEPi at the cpu preset's size, freshly initialized (the cost of a forward does not depend on the
weights), on each resolution of the task, and times it: seconds per evaluation, per environment
step, and the share of the policy's forward in it; and the kNN of the high-resolution keypoints
(``hepi.graph.knn``, in blocks) against the dense [B, N, N] formulation, alternating in one run.

    python benchmarks/eval_cost.py --task rigid-pushing --scenes 50

Writes benchmarks/results/eval_cost-<task>.json (or ``--out``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch

import hepi
from hepi.eval.noise import add_observation_noise
from hepi.graph import knn
from hepi.nn import make_policy
from hepi.rl.episodes import Actor, run_episodes
from hepi.rl.memory import keep_freed_memory
from hepi.rl.normalize import VecNormalizer

OUT_DIR = Path(__file__).parent / "results"


class TimedPolicy(torch.nn.Module):
    """The policy, with the seconds spent in its forward summed in ``seconds``."""

    def __init__(self, policy: torch.nn.Module):
        super().__init__()
        self.policy, self.seconds = policy, 0.0

    def mean_std(self, graph):
        start = time.perf_counter()
        out = self.policy.mean_std(graph)
        self.seconds += time.perf_counter() - start
        return out


def measure(task_id: str, resolution: str, scenes: int, noise: dict[str, float] | None) -> dict:
    task = hepi.make(task_id, num_envs=scenes, seed=0, resolution=resolution)
    policy = TimedPolicy(make_policy("hepi", task, ori_dim=8, hidden=32))
    normalizer = VecNormalizer.for_spec(task.spec)
    generator = torch.Generator().manual_seed(0)

    def transform(obs):
        return (
            obs
            if noise is None
            else add_observation_noise(obs, task.spec, noise["pos"], noise["vel"], generator)
        )

    start = time.perf_counter()
    run_episodes(task, Actor.of_policy(policy, normalizer), transform=transform)
    seconds = time.perf_counter() - start
    return {
        "resolution": resolution,
        "noise": noise,
        "obj_nodes": task.spec.num_obj,
        "scenes": scenes,
        "seconds": seconds,
        "ms_per_step": 1e3 * seconds / task.spec.horizon,
        "policy_fraction": policy.seconds / seconds,
    }


def dense_knn(pos: torch.Tensor, mask: torch.Tensor, k: int) -> torch.Tensor:
    """The naive kNN: the whole [B, N, N] distance matrix, masked, then top-k (no padding rule)."""
    N = pos.shape[1]
    dist = torch.cdist(pos, pos).masked_fill(~mask[:, None, :] | torch.eye(N, dtype=torch.bool), float("inf"))
    return dist.topk(k, dim=-1, largest=False).indices


def knn_against_dense(task_id: str, scenes: int, repeats: int = 3) -> dict:
    """hepi.graph.knn (blocks) against :func:`dense_knn` on the high-resolution keypoints of
    ``scenes`` envs, alternating ``repeats`` times; the medians and their ratio."""
    task = hepi.make(task_id, num_envs=scenes, seed=0, resolution="high")
    obs = task.reset()
    times: dict[str, list[float]] = {"dense": [], "blocks": []}
    for _ in range(repeats):
        for name, fn in (("dense", dense_knn), ("blocks", knn)):
            start = time.perf_counter()
            fn(obs.obj.pos, obs.obj.mask, task.spec.knn_k)
            times[name].append(time.perf_counter() - start)
    med = {name: statistics.median(ts) for name, ts in times.items()}
    return {"obj_nodes": task.spec.num_obj, "scenes": scenes, "dense_s": med["dense"],
            "blocks_s": med["blocks"], "ratio": med["dense"] / med["blocks"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="rigid-pushing")
    parser.add_argument(
        "--scenes", type=int, default=50, help="evaluation scenes (the preset's eval.num_envs)"
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    keep_freed_memory()
    rows = []
    for res in ("low", "high"):
        rows.append(r := measure(args.task, res, args.scenes, {"pos": 0.01, "vel": 0.05}))
        print(
            f"{r['resolution']:4s} ({r['obj_nodes']} nodes) noise {r['noise']}: {r['seconds']:.1f} s per "
            f"evaluation of {r['scenes']} scenes ({r['ms_per_step']:.0f} ms per step, policy "
            f"{r['policy_fraction']:.0%})",
            flush=True,
        )
    ratio = knn_against_dense(args.task, args.scenes)
    print(f"kNN over {ratio['obj_nodes']} nodes x {ratio['scenes']} envs: {ratio['blocks_s']:.2f} s in "
          f"blocks, {ratio['dense_s']:.2f} s dense ({ratio['ratio']:.1f}x)", flush=True)
    out = args.out or OUT_DIR / f"eval_cost-{args.task}.json"
    result = {"task": args.task, "threads": args.threads, "rows": rows, "knn": ratio}
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
