# Rigid-Insertion-Two-Agents on a 2-core CPU: all eight insertion shapes, 32 envs x 100 steps.
# Same sizes as the tuned rigid-sliding preset.
num_envs: 32
total_frames: 4000000
max_minutes: 90
minibatch_size: 128
epochs: 2
lr_actor: 1.0e-3
lr_critic: 1.0e-3
value_clip: null
eval:
  num_envs: 50
trust_region:
  cov_bound: 0.005
