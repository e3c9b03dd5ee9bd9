# @package _global_
# scale=smoke: seconds per run, for tests and a first look: one iteration of 2 envs with 8-wide
# networks on the CPU preset, no periodic evaluation (one at the end, 2 scenes).
defaults:
  - override /preset: cpu
scale: smoke
num_envs: 2
total_frames: 1           # one iteration (num_envs x rollout_steps frames)
max_minutes: null
epochs: 1
minibatch_size: 100
tensorboard: false
critic:
  hidden: 8
model:
  options:
    hidden: 8
eval:
  every: 0
  num_envs: 2
