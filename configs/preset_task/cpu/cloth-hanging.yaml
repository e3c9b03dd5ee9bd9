# Cloth-Hanging on a 2-core CPU: 8 envs x 100 steps = 800 frames per batch.
num_envs: 8
rollout_steps: 100
total_frames: 200000
max_minutes: 120
minibatch_size: 200
epochs: 5
eval:
  num_envs: 8
trust_region:
  coef: 4.0
  cov_bound: 0.001
