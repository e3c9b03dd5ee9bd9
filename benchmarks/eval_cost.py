"""What one evaluation costs at low and high object resolution (the `robustness` experiment's grid).

Runs the evaluation a trained run gets (``hepi.rl.episodes.run_episodes``: one mean-action episode
on each of ``--scenes`` fixed scenes, with the evaluation noise, which adds a kNN per step) with
HEPi at the cpu preset's size, freshly initialized (the cost of a forward does not depend on the
weights), on each resolution of the task, and times it: seconds per evaluation, per environment
step, and the share of the policy's forward in it. At every step it also runs, timed apart and
alternating in order, what the code did before: the policy on the padded batch (hepi calls it
per object-node count, ``hepi.graph.by_obj_count``) and the kNN of the noisy keypoints in blocks
(``knn_blocks``; hepi's ``knn`` takes a k-d tree from 256 nodes): the evaluation's cost both ways
from one run. Then the kNN of the high-resolution keypoints alone, tree / blocks / the dense
[B, N, N] formulation, alternating.

    python benchmarks/eval_cost.py --task rigid-pushing --scenes 50

Writes benchmarks/results/eval_cost-<task>.json (or ``--out``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from contextlib import contextmanager
from pathlib import Path

import torch

import hepi
from hepi.eval.noise import add_observation_noise
from hepi.graph import by_obj_count, knn, knn_blocks, knn_tree
from hepi.nn import make_policy
from hepi.rl.episodes import Actor, run_episodes
from hepi.rl.memory import keep_freed_memory
from hepi.rl.normalize import VecNormalizer

OUT_DIR = Path(__file__).parent / "results"


class Stopwatch:
    """Seconds summed per name: ``with watch("policy"): ...``."""

    def __init__(self):
        self.seconds: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str):
        start = time.perf_counter()
        yield
        self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - start


class ComparingActor(Actor):
    """The evaluation's actor (the mean per object-node count, hepi's default), timed, with the
    padded call beside it at every step (the order alternating; its action is dropped)."""

    def __init__(self, actor: Actor, watch: Stopwatch):
        super().__init__(actor.normalizer, actor.mean, actor.device)
        self.watch, self.steps = watch, 0

    @torch.no_grad()
    def __call__(self, obs):
        graph, self.steps = self.observe(obs), self.steps + 1
        for variant in ("grouped", "padded")[:: 1 if self.steps % 2 else -1]:
            with self.watch(f"policy {variant}"):
                if variant == "grouped":
                    action = by_obj_count(self.mean, graph)
                else:
                    self.mean(graph)
        return action.float().cpu()


def measure(task_id: str, resolution: str, scenes: int, noise: dict[str, float]) -> dict:
    """One noisy evaluation with hepi's defaults; at every step also the policy on the padded batch
    and the kNN of the noisy keypoints by both paths (alternating), timed apart."""
    task = hepi.make(task_id, num_envs=scenes, seed=0, resolution=resolution)
    policy = make_policy("hepi", task, ori_dim=8, hidden=32)
    watch = Stopwatch()
    actor = ComparingActor(Actor.of_policy(policy, VecNormalizer.for_spec(task.spec)), watch)
    generator = torch.Generator().manual_seed(0)

    def transform(obs):
        noisy = add_observation_noise(obs, task.spec, noise["pos"], noise["vel"], generator)  # hepi's kNN
        pair = (("knn default", knn), ("knn blocks", knn_blocks))
        for name, fn in pair[:: 1 if actor.steps % 2 else -1]:
            with watch(name):
                fn(noisy.obj.pos, noisy.obj.mask, task.spec.knn_k)
        return noisy

    start = time.perf_counter()
    run_episodes(task, actor, transform=transform)
    t = watch.seconds
    shadow = t["policy padded"] + t["knn default"] + t["knn blocks"]  # work the evaluation does not do
    seconds = time.perf_counter() - start - shadow
    before = seconds - t["policy grouped"] + t["policy padded"] - t["knn default"] + t["knn blocks"]
    return {
        "resolution": resolution,
        "noise": noise,
        "obj_nodes": task.spec.num_obj,
        "mean_real_obj_nodes": float(task.reset().obj.mask.sum(1).float().mean()),
        "scenes": scenes,
        "seconds": seconds,
        "ms_per_step": 1e3 * seconds / task.spec.horizon,
        "policy_fraction": t["policy grouped"] / seconds,
        "seconds_padded_blocks": before,
        "ratio": before / seconds,
        "policy_ratio": t["policy padded"] / t["policy grouped"],
        "knn_ratio": t["knn blocks"] / t["knn default"],
        "parts_s": t,
    }


def dense_knn(pos: torch.Tensor, mask: torch.Tensor, k: int) -> torch.Tensor:
    """The naive kNN: the whole [B, N, N] distance matrix, masked, then top-k (no padding rule)."""
    N = pos.shape[1]
    dist = torch.cdist(pos, pos).masked_fill(~mask[:, None, :] | torch.eye(N, dtype=torch.bool), float("inf"))
    return dist.topk(k, dim=-1, largest=False).indices


def knn_against_dense(task_id: str, scenes: int, repeats: int = 3) -> dict:
    """hepi.graph's kNN (the k-d tree, and blocks) against :func:`dense_knn` on the high-resolution
    keypoints of ``scenes`` envs, alternating ``repeats`` times; the medians and the ratios."""
    task = hepi.make(task_id, num_envs=scenes, seed=0, resolution="high")
    obs = task.reset()
    times: dict[str, list[float]] = {"dense": [], "blocks": [], "tree": []}
    for _ in range(repeats):
        for name, fn in (("dense", dense_knn), ("blocks", knn_blocks), ("tree", knn_tree)):
            start = time.perf_counter()
            fn(obs.obj.pos, obs.obj.mask, task.spec.knn_k)
            times[name].append(time.perf_counter() - start)
    med = {name: statistics.median(ts) for name, ts in times.items()}
    return {"obj_nodes": task.spec.num_obj, "scenes": scenes, "dense_s": med["dense"],
            "blocks_s": med["blocks"], "tree_s": med["tree"], "ratio": med["dense"] / med["blocks"],
            "tree_ratio": med["blocks"] / med["tree"]}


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
            f"{r['policy_fraction']:.0%}); padded with the kNN in blocks {r['seconds_padded_blocks']:.1f} s "
            f"({r['ratio']:.2f}x; policy {r['policy_ratio']:.2f}x, kNN {r['knn_ratio']:.2f}x)",
            flush=True,
        )
    ratio = knn_against_dense(args.task, args.scenes)
    print(f"kNN over {ratio['obj_nodes']} nodes x {ratio['scenes']} envs: {ratio['tree_s']:.2f} s by the "
          f"k-d tree, "
          f"{ratio['blocks_s']:.2f} s in blocks ({ratio['tree_ratio']:.1f}x), {ratio['dense_s']:.2f} s dense "
          f"({ratio['ratio']:.1f}x of blocks)", flush=True)
    out = args.out or OUT_DIR / f"eval_cost-{args.task}.json"
    result = {"task": args.task, "threads": args.threads, "rows": rows, "knn": ratio}
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
