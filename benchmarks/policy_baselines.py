"""The untrained reference points of a task on its fixed evaluation scenes: the zero action (the
grippers hold still) and uniformly random actions, through the evaluation of ``hepi eval``
(hepi.rl.episodes.run_episodes, the same scenes and seed): success, return, every reward term
summed over the episode and at its last step (e.g. rope-shaping's final shape error). For
rope-shaping also a geometric reference: the rope laid straight on the W's chord (its end points on
the W's, the vertices evenly spaced), scored with the task's shape error and success RMS.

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
from hepi.rl.episodes import run_episodes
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
        result[name] = run_episodes(task, policy, normalizer)
        r = result[name]
        print(f"{name:7s} success {r['success_rate']:.3f}  return {r['return_mean']:.2f}  " + "  ".join(
            f"{k} {v:.4g}" for k, v in r.items() if k.startswith(("term/", "final/"))), flush=True)
    if args.task == "rope-shaping":
        result["chord"] = chord_reference()
        print(f"chord   final shape {result['chord']['final_shape']:.4g}  final RMS "
              f"{result['chord']['final_rms']:.3f} m (success below {rope_shaping.SUCCESS_RMS} m)")
    out = args.out or OUT_DIR / f"policy_baselines-{args.task}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2, default=list) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
