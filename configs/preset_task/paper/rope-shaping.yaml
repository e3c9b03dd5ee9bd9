# Rope-Shaping, paper appendix table: 200 envs x 200 steps = 40k frames per batch, 10M frames.
num_envs: 200
rollout_steps: 200
total_frames: 10000000
minibatch_size: 200
max_grad_norm: 1.0
trust_region:
  coef: 1.0
  cov_bound: 0.0025
