# Rigid-Sliding on a 2-core CPU: all ten shapes, 32 envs x 100 steps = 3200 frames per batch,
# many small minibatch steps (the paper does 500 per batch), a 60-minute wall-clock budget.
num_envs: 32
total_frames: 2000000
max_minutes: 60
minibatch_size: 128
epochs: 2
lr_actor: 1.0e-3
lr_critic: 1.0e-3
value_clip: null
eval:
  num_envs: 50
trust_region:
  cov_bound: 0.005
