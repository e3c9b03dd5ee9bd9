"""A TorchRL PPO loop with the HEPi policy and hepi's critic on Rigid-Sliding (hepi.torchrl).

TorchRL's own parts throughout: the batched env (``hepi.make_torchrl``), a ``Collector``, GAE and
``ClipPPOLoss`` over the policy and critic wrapped as TensorDict modules. No observation
normalization, no trust region: the plumbing, not hepi's trainer (``hepi train``), which learns
the task in minutes (docs/RESULTS.md).

    python examples/torchrl_ppo_hepi.py            # default size: a few minutes on 2 cores
    python examples/torchrl_ppo_hepi.py --tiny     # seconds (the test's size)
"""

from __future__ import annotations

import argparse
import time

import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.objectives import ClipPPOLoss

import hepi
from hepi.nn import make_critic, make_policy
from hepi.torchrl import actor, value


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--steps-per-batch", type=int, default=25, help="env steps per collection")
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--epochs", type=int, default=4)
    parser.add_argument("--minibatch", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tiny", action="store_true", help="two small iterations: checks the plumbing only")
    args = parser.parse_args(argv)
    if args.tiny:
        args.num_envs, args.steps_per_batch, args.iterations, args.epochs, args.minibatch = 4, 8, 2, 1, 16
    torch.manual_seed(args.seed)
    env = hepi.make_torchrl("rigid-sliding", args.num_envs, seed=args.seed)
    policy = make_policy("hepi", env.task, ori_dim=8, hidden=32)
    critic = make_critic(env.task)
    pi, v = actor(policy, env), value(critic, env)
    loss = ClipPPOLoss(pi, v, clip_epsilon=0.2, entropy_coeff=0.005)
    loss.make_value_estimator(gamma=0.99, lmbda=0.95)
    optim = torch.optim.Adam(loss.parameters(), lr=3e-4)
    frames = args.num_envs * args.steps_per_batch
    collector = Collector(env, pi, frames_per_batch=frames, total_frames=frames * args.iterations,
                          auto_register_policy_transforms=False)
    start, log = time.perf_counter(), []
    for i, batch in enumerate(collector):
        with torch.no_grad():
            loss.value_estimator(batch)
        flat = batch.reshape(-1)
        for _ in range(args.epochs):
            for idx in torch.randperm(flat.shape[0]).split(args.minibatch):
                terms: TensorDict = loss(flat[idx])
                total = terms["loss_objective"] + terms["loss_critic"] + terms["loss_entropy"]
                optim.zero_grad()
                total.backward()
                optim.step()
        collector.update_policy_weights_()
        row = {"iteration": i, "mean_reward": float(batch["next", "reward"].mean()),
               "success": float(batch["next", "success"].float().mean())}
        log.append(row)
        print(row, flush=True)
    collector.shutdown()
    elapsed = round(time.perf_counter() - start, 1)
    return {"iterations": log, "frames": frames * args.iterations, "train_s": elapsed}


if __name__ == "__main__":
    main()
