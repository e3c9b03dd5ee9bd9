"""The untrained reference points of a task on its fixed evaluation scenes: the zero action (the
grippers hold still) and uniformly random actions, through the evaluation of ``hepi eval``
(hepi.rl.episodes.run_episodes, the same scenes and seed): success, return, every reward term
summed over the episode and at its last step (e.g. rope-shaping's final shape error). For
rope-shaping also a geometric reference: the rope laid straight on the W's chord (its end points on
the W's, the vertices evenly spaced), scored with the task's shape error and success RMS; and the
rope's mobility on the same scenes: how far its vertices move in one episode when both grippers pull
at full action along the rope or across it, against how far the W needs them to move.

    python benchmarks/policy_baselines.py --task rope-shaping [--num-envs 200] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

import hepi
from hepi.nn.heads import GaussianPolicy
from hepi.rl.config import EvalConfig
from hepi.rl.episodes import Actor, run_episodes
from hepi.rl.normalize import VecNormalizer
from hepi.tasks import rope_shaping
from hepi.tasks.lasa import w_target

OUT_DIR = Path(__file__).parent / "results"


class ConstantPolicy(GaussianPolicy):
    """Mean action 0 (hold still)."""

    def mean_std(self, graph):
        shape = (graph.batch_size, *self.spec.action_shape)
        return torch.zeros(shape), torch.ones(shape)


class UniformPolicy(GaussianPolicy):
    """A 'mean' action drawn uniformly from [-1, 1] per component and step (seeded)."""

    def __init__(self, spec, seed: int = 0):
        super().__init__(spec)
        self.generator = torch.Generator().manual_seed(seed)

    def mean_std(self, graph):
        shape = (graph.batch_size, *self.spec.action_shape)
        return torch.rand(shape, generator=self.generator) * 2 - 1, torch.ones(shape)


def chord_reference() -> dict[str, float]:
    """Rope-shaping's straight rope on the W's chord: ||D - D*||^2 and the RMS that success
    thresholds (offsets from the chord's mid-point; the same for every target yaw)."""
    w = w_target(rope_shaping.N_VERTICES, rope_shaping.LENGTH)  # [N, 2] (m)
    t = np.linspace(0.0, 1.0, len(w))[:, None]
    chord = w[0] + t * (w[-1] - w[0])  # [N, 2]: the straight rope between the W's end points
    shape = ((rope_shaping.shape_descriptor(chord[None]) - rope_shaping.shape_descriptor(w[None])) ** 2).sum()
    rms = rope_shaping.offset_rms(chord[None], w[None])[0]
    return {"final_shape": float(shape), "final_rms": float(rms), "success_rms": rope_shaping.SUCCESS_RMS}


def rope_mobility(num_envs: int, seed: int) -> dict[str, dict[str, float]]:
    """Rope-shaping on its evaluation scenes: vertex displacements (m) after HORIZON - 1 steps (the
    last step resets the scene) with both grippers at full action along the rope (end 0 -> end N-1)
    or across it, against the W's need (each vertex to its W point, the W translated to fit best).

    -> {"along" | "across": mid-point and RMS over vertices of the displacement, "needed": the same
    of the best-fit displacement}.
    """
    result = {}
    for name in ("along", "across"):
        task = hepi.make("rope-shaping", num_envs=num_envs, seed=seed, nthread=1)
        task.reset()
        start = task.rope_positions().copy()  # [B, N, 2]
        axis = start[:, -1] - start[:, 0]
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        if name == "across":
            axis = np.stack([-axis[:, 1], axis[:, 0]], axis=-1)
        action = torch.from_numpy(np.repeat(axis[:, None, None], 2, axis=1)).float()  # [B, 2, 1, 2]
        for _ in range(task.HORIZON - 1):
            task.step(action)
        result[name] = _displacement(task.rope_positions() - start)
        if name == "along":  # the W's need, from the same start (target points shifted to fit best)
            need = task.target_points() - start
            result["needed"] = _displacement(need - need.mean(axis=1, keepdims=True))
    return result


def _displacement(d: np.ndarray) -> dict[str, float]:
    """d [B, N, 2] -> the mean over scenes of the mid vertex's and the RMS over vertices' distance."""
    norm = np.linalg.norm(d, axis=-1)
    return {
        "mid_m": float(norm[:, norm.shape[1] // 2].mean()),
        "rms_m": float(np.sqrt((norm**2).mean(axis=1)).mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", required=True, choices=hepi.list_tasks())
    parser.add_argument("--num-envs", type=int, default=200)
    parser.add_argument("--seed", type=int, default=EvalConfig.seed, help="evaluation scenes' seed")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    task = hepi.make(args.task, num_envs=args.num_envs, seed=args.seed, nthread=1)
    normalizer = VecNormalizer.for_spec(task.spec)
    result = {"task": args.task, "num_envs": args.num_envs, "seed": args.seed, "options": dict(task.options)}
    for name, policy in (("zero", ConstantPolicy(task.spec)), ("random", UniformPolicy(task.spec))):
        result[name] = run_episodes(task, Actor.of_policy(policy, normalizer))
        r = result[name]
        print(
            f"{name:7s} success {r['success_rate']:.3f}  return {r['return_mean']:.2f}  "
            + "  ".join(f"{k} {v:.4g}" for k, v in r.items() if k.startswith(("term/", "final/"))),
            flush=True,
        )
    if args.task == "rope-shaping":
        result["chord"] = chord_reference()
        print(
            f"chord   final shape {result['chord']['final_shape']:.4g}  final RMS "
            f"{result['chord']['final_rms']:.3f} m (success below {rope_shaping.SUCCESS_RMS} m)"
        )
        result["mobility"] = rope_mobility(args.num_envs, args.seed)
        for name, d in result["mobility"].items():
            print(f"{name:7s} vertex displacement: mid-point {d['mid_m']:.2f} m, RMS {d['rms_m']:.2f} m")
    out = args.out or OUT_DIR / f"policy_baselines-{args.task}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2, default=list) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
