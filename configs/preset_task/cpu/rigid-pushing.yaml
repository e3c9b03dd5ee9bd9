# Rigid-Pushing on a 2-core CPU: all ten shapes, 128 envs x 100 steps = 12800 frames per iteration
# (as insertion: with 32 envs the rod did not learn to approach in 259k frames; docs/RESULTS.md,
# Learning), minibatch 512 (sliding's 25 steps per epoch); training noise 0.01 (ref).
num_envs: 128
total_frames: 4000000
max_minutes: 90
minibatch_size: 512
epochs: 2
lr_actor: 1.0e-3
lr_critic: 1.0e-3
value_clip: null
normalizer:
  noise_std: 0.01
eval:
  num_envs: 50
trust_region:
  cov_bound: 0.005
