"""The KL projection's root finder against plain bisection, in one run.

    python benchmarks/trpl_solver.py     # -> benchmarks/results/trpl_solver.json

hepi.rl.trpl.kl._solve_t (safeguarded Newton from g's expansion at 0) against the bisection it
replaced (60 halvings of [0, 1], then 4 Newton steps), on the variance ratios of a trust region
in training (rho = exp(0.3 z), 3 action dimensions, bound 0.005: the rigid presets' cov_bound), per
batch of states (the minibatch shards of the CPU presets and a whole batch): median time of
``--repeats`` calls, the largest |g(t) - bound| of each, and the largest difference of their roots.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch

from hepi.rl.trpl import kl

OUT = Path(__file__).parent / "results" / "trpl_solver.json"


def bisection(rho: torch.Tensor, bound: float) -> torch.Tensor:
    """The reference: 60 bisection steps on [0, 1], then 4 Newton steps clamped to the bracket."""
    lo = torch.zeros(rho.shape[:-1], dtype=rho.dtype)
    hi = torch.ones_like(lo)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        above = kl._g(mid, rho) > bound
        hi, lo = torch.where(above, mid, hi), torch.where(above, lo, mid)
    t = 0.5 * (lo + hi)
    for _ in range(4):
        step = (kl._g(t, rho) - bound) / kl._slope(t, rho).clamp_min(torch.finfo(rho.dtype).tiny)
        t = torch.where(torch.isfinite(step), (t - step).clamp(lo, hi), t)
    return t


def median_s(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--bound", type=float, default=0.005)
    args = parser.parse_args()
    torch.set_num_threads(1)
    g = torch.Generator().manual_seed(0)
    rows = []
    for states in (64, 128, 512, 3200):
        rho = torch.exp(0.3 * torch.randn(4 * states, 3, generator=g, dtype=torch.float64))
        rho = rho[kl.cov_part(1 / rho, torch.ones_like(rho)) > args.bound][:states]
        new, ref = kl._solve_t(rho, args.bound), bisection(rho, args.bound)
        row = {"states": len(rho),
               "newton_s": median_s(lambda rho=rho: kl._solve_t(rho, args.bound), args.repeats),
               "bisection_s": median_s(lambda rho=rho: bisection(rho, args.bound), args.repeats),
               "newton_max_abs_excess": (kl._g(new, rho) - args.bound).abs().max().item(),
               "bisection_max_abs_excess": (kl._g(ref, rho) - args.bound).abs().max().item(),
               "max_abs_root_difference": (new - ref).abs().max().item()}
        row["speedup"] = row["bisection_s"] / row["newton_s"]
        rows.append(row)
        print(f"{row['states']:5d} states: Newton {row['newton_s'] * 1e3:.2f} ms, bisection "
              f"{row['bisection_s'] * 1e3:.2f} ms (x{row['speedup']:.1f}); |g - bound| "
              f"{row['newton_max_abs_excess']:.1e} / {row['bisection_max_abs_excess']:.1e}")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({"bound": args.bound, "rows": rows}, indent=2) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
