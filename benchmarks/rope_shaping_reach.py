"""How close to the W can Rope-Shaping's two grippers bring the rope at all? An open-loop search per
scene: the cross-entropy method (CEM) over piecewise-linear gripper velocity profiles, each
candidate simulated on the task itself (the same physics, action clamp and scale, horizon), scored by
the success measure (`rope_shaping.offset_rms`: the rope's offsets from its chord's mid-point against
the W's, RMS over vertices) after the episode's HORIZON - 1 steps (the last step resets the scene).

The best RMS found is an upper bound on the best attainable one (a search, not an optimum): if it
falls below `SUCCESS_RMS` the threshold is within the embodiment's reach on that scene; if it stays
far above, the search gives no path to success.

    python benchmarks/rope_shaping_reach.py [--scenes 8] [--iterations 20] [--population 64]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

import hepi
from hepi.rl.config import EvalConfig
from hepi.tasks import rope_shaping

OUT = Path(__file__).parent / "results" / "rope_shaping_reach.json"


def evaluation_scenes(num_scenes: int, seed: int) -> tuple[object, dict]:
    """The first ``num_scenes`` evaluation scenes (``hepi eval``'s seed): the task and its state."""
    task = hepi.make("rope-shaping", num_envs=num_scenes, seed=seed, nthread=1)
    task.reset()
    return task, task.get_state()


def one_scene(state: dict, i: int) -> dict:
    """Scene ``i`` of a multi-env state (its rows)."""
    return state | {"physics": state["physics"][i], "scene": {k: v[i] for k, v in state["scene"].items()}}


def broadcast(scene: dict, num_envs: int) -> dict:
    """One scene's state copied into every one of ``num_envs`` envs (a task.set_state dict)."""
    return scene | {"num_envs": num_envs,
                    "physics": np.repeat(scene["physics"][None], num_envs, axis=0),
                    "scene": {k: np.repeat(np.asarray(v)[None], num_envs, axis=0)
                              for k, v in scene["scene"].items()},
                    "prev_action": np.zeros((num_envs, 2, 1, 2))}


def profiles(knots: np.ndarray, steps: int) -> np.ndarray:
    """knots [P, K, 4] (normalized velocity per gripper axis at K evenly spaced times) ->
    actions [steps, P, 2, 1, 2], linear between knots, clamped to [-1, 1]."""
    times = np.linspace(0.0, knots.shape[1] - 1, steps)
    low = np.minimum(times.astype(int), knots.shape[1] - 2)
    frac = (times - low)[None, :, None]
    values = knots[:, low] * (1 - frac) + knots[:, low + 1] * frac  # [P, steps, 4]
    return np.clip(values, -1.0, 1.0).transpose(1, 0, 2).reshape(steps, -1, 2, 1, 2)


def rollout(task, state: dict, knots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Final offset RMS (m) and shape error ||D - D*||^2 [P] of each env's episode from ``state``."""
    task.set_state(state)
    for action in profiles(knots, task.HORIZON - 1):
        task.step(torch.from_numpy(action).float())
    return rope_shaping.offset_rms(task.rope_positions(), task.target_points()), task.shape_error()


def cem(task, scene: dict, knots: int, iterations: int, elites: int, std: float,
        rng: np.random.Generator) -> dict:
    """CEM over [K, 4] knot profiles; the population is the task's num_envs, the best kept."""
    mean = np.zeros((knots, 4))
    sigma = np.full((knots, 4), std)
    best = (np.inf, np.inf, None)
    history = []
    for _ in range(iterations):
        pop = mean + sigma * rng.standard_normal((task.num_envs, knots, 4))
        if best[2] is not None:
            pop[0] = best[2]  # the best so far stays in the population
        rms, shape = rollout(task, broadcast(scene, task.num_envs), pop)
        order = np.argsort(rms)
        if rms[order[0]] < best[0]:
            best = (float(rms[order[0]]), float(shape[order[0]]), pop[order[0]].copy())
        elite = pop[order[:elites]]
        mean, sigma = elite.mean(axis=0), elite.std(axis=0) + 0.05
        history.append(best[0])
    return {"best_rms_m": best[0], "best_shape_error": best[1], "history_rms_m": history,
            "best_knots": best[2].tolist()}


def plot(start: np.ndarray, final: np.ndarray, target: np.ndarray, rms: np.ndarray, path: Path) -> None:
    """One panel per scene: the W, the rope at the start and at the end of the best profile, each as
    offsets from its chord's mid-point (what success compares) [S, N, 2] (m)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def centred(p):
        return p - 0.5 * (p[:, :1] + p[:, -1:])

    cols = min(4, len(rms))
    rows = -(-len(rms) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3 * cols, 3 * rows), squeeze=False)
    for ax, s, f, t, r in zip(axes.flat, centred(start), centred(final), centred(target), rms, strict=False):
        ax.plot(*t.T, color="tab:green", lw=3, alpha=0.6, label="W (target)")
        ax.plot(*s.T, color="0.6", lw=1, ls="--", label="rope at the start")
        ax.plot(*f.T, color="tab:orange", lw=1.5, label="rope, best profile")
        ax.set_title(f"RMS {r:.2f} m", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in axes.flat[len(rms):]:
        ax.axis("off")
    fig.legend(*axes.flat[0].get_legend_handles_labels(), loc="lower center", ncol=3, fontsize=8)
    fig.suptitle("Rope-Shaping: the best open-loop profiles found "
                 f"(success: RMS < {rope_shaping.SUCCESS_RMS} m)", fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=8, help="evaluation scenes searched (the first N)")
    parser.add_argument("--population", type=int, default=64, help="candidates per CEM iteration")
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--elites", type=int, default=8)
    parser.add_argument("--knots", type=int, default=8, help="velocity knots per gripper axis")
    parser.add_argument("--std", type=float, default=0.6, help="initial std of the knots (normalized)")
    parser.add_argument("--seed", type=int, default=0, help="the search's seed")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(args.seed)
    task = hepi.make("rope-shaping", num_envs=args.population, seed=0, nthread=1)
    task.reset()
    scenes, state = evaluation_scenes(args.scenes, EvalConfig.seed)
    start_positions = scenes.rope_positions().copy()  # [S, N, 2]
    results = []
    start = time.time()
    for i in range(args.scenes):
        r = cem(task, one_scene(state, i), args.knots, args.iterations, args.elites, args.std, rng)
        results.append(r)
        print(f"scene {i}: best RMS {r['best_rms_m']:.3f} m (success below {rope_shaping.SUCCESS_RMS}), "
              f"shape error {r['best_shape_error']:.0f}  [{time.time() - start:.0f} s]", flush=True)
    rms = np.array([r["best_rms_m"] for r in results])
    replay, _ = rollout(scenes, state, np.array([r["best_knots"] for r in results]))  # all scenes at once
    if not np.allclose(replay, rms, atol=1e-6):
        raise RuntimeError(f"the best profiles replayed together give RMS {replay}, searched {rms}")
    plot(start_positions, scenes.rope_positions(), scenes.target_points(), rms, args.out.with_suffix(".png"))
    summary = {"scenes": args.scenes, "population": args.population, "iterations": args.iterations,
               "elites": args.elites, "knots": args.knots, "std": args.std, "seed": args.seed,
               "eval_seed": EvalConfig.seed, "success_rms_m": rope_shaping.SUCCESS_RMS,
               "best_rms_m": {"median": float(np.median(rms)), "min": float(rms.min()),
                              "max": float(rms.max())},
               "below_success_rms": int((rms < rope_shaping.SUCCESS_RMS).sum()),
               "seconds": round(time.time() - start, 1), "per_scene": results}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=2) + "\n")
    print(f"best RMS median {summary['best_rms_m']['median']:.3f} m over {args.scenes} scenes, "
          f"{summary['below_success_rms']} below {rope_shaping.SUCCESS_RMS} m; wrote {args.out}")


if __name__ == "__main__":
    main()
