# Rigid-Insertion-Two-Agents, paper appendix table: 1000 envs x 100 steps, 6M frames.
num_envs: 1000
rollout_steps: 100
total_frames: 6000000
minibatch_size: 1000
epochs: 5
trust_region:
  coef: 1.0
  cov_bound: 0.0025
