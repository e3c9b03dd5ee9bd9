# Rigid-Sliding, paper appendix table: 1000 envs x 100 steps = 100k frames per batch, 20M frames.
num_envs: 1000
rollout_steps: 100
total_frames: 20000000
minibatch_size: 1000
epochs: 5
trust_region:
  coef: 4.0
  cov_bound: 0.001
