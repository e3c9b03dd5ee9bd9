# Rigid-Insertion on a 2-core CPU: one shape (plus), 64 envs x 100 steps.
task:
  options:
    shapes: [plus]
num_envs: 64
rollout_steps: 100
total_frames: 1000000
minibatch_size: 800
epochs: 5
trust_region:
  coef: 1.0
  cov_bound: 0.0025
