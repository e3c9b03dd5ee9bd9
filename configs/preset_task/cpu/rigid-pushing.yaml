# Rigid-Pushing on a 2-core CPU: all ten shapes, 32 envs x 100 steps; training noise 0.01 (ref).
# Same sizes as the tuned rigid-sliding preset.
num_envs: 32
rollout_steps: 100
total_frames: 4000000
max_minutes: 90
minibatch_size: 128
epochs: 2
lr_actor: 1.0e-3
lr_critic: 1.0e-3
value_clip: null
normalizer:
  noise_std: 0.01
eval:
  every: 5
  num_envs: 50
trust_region:
  cov_bound: 0.005
