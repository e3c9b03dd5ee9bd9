# Rigid-Insertion on a 2-core CPU: all eight insertion shapes, 128 envs x 100 steps = 12800 frames
# per iteration (4x sliding's: with 32 envs the translation's effect on the advantages drowns in the
# rotation term's noise; docs/notes/rigid-insertion.md), minibatch 512 (sliding's 25 steps per epoch).
num_envs: 128
total_frames: 4000000
max_minutes: 90
minibatch_size: 512
epochs: 2
lr_actor: 1.0e-3
lr_critic: 1.0e-3
value_clip: null
eval:
  num_envs: 50
trust_region:
  cov_bound: 0.005
