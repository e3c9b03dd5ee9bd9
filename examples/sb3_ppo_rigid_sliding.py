"""Stable-Baselines3 PPO with an MLP on Rigid-Sliding through the Gymnasium env (flat observations).

SB3 steps its own vector of single envs (``make_vec_env``: n_envs ``hepi/RigidSliding-v0``, each
one hepi task of one env); the trained policy is then evaluated on one batched vector env of
``--eval-envs`` scenes (``gymnasium.make_vec``). An MLP sees raw coordinates, not the graph: this
shows the plumbing, it is not the benchmark's model (HEPi: ``hepi train``).

    python examples/sb3_ppo_rigid_sliding.py            # default size: a few minutes on 2 cores
    python examples/sb3_ppo_rigid_sliding.py --tiny     # seconds (the test's size)
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

import hepi  # noqa: F401  (registers the hepi/... ids)

ENV_ID = "hepi/RigidSliding-v0"


def evaluate(model: PPO, num_envs: int, seed: int) -> dict:
    """One episode of the deterministic policy in each of ``num_envs`` envs of one batched task."""
    envs = gym.make_vec(ENV_ID, num_envs=num_envs, obs_mode="flat", nthread=1)
    obs, _ = envs.reset(seed=seed)
    total = np.zeros(num_envs)
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = envs.step(action.astype(np.float32))
        total += reward
        if (terminated | truncated).all():
            success = info["final_info"]["success"]
            break
    envs.close()
    return {"mean_return": float(total.mean()), "success_rate": float(success.mean())}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--timesteps", type=int, default=60_000)
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--eval-envs", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tiny", action="store_true", help="a few hundred steps: checks the plumbing only")
    args = parser.parse_args(argv)
    if args.tiny:
        args.timesteps, args.n_envs, args.eval_envs = 256, 2, 4
    torch.set_num_threads(1)
    envs = make_vec_env(ENV_ID, n_envs=args.n_envs, seed=args.seed, env_kwargs={"obs_mode": "flat"})
    n_steps = 64 if args.tiny else 512
    model = PPO("MlpPolicy", envs, n_steps=n_steps, batch_size=64, seed=args.seed, verbose=0)
    start = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    result = {"timesteps": model.num_timesteps, "train_s": round(time.perf_counter() - start, 1),
              **evaluate(model, args.eval_envs, seed=10_000 + args.seed)}
    print(result)
    return result


if __name__ == "__main__":
    main()
