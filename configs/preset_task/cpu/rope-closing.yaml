# Rope-Closing on a 2-core CPU: 16 envs x 200 steps = 3200 frames per batch.
num_envs: 16
rollout_steps: 200
total_frames: 400000
max_minutes: 90
minibatch_size: 200
epochs: 3              # 1.38x frames/s over 5, and 70% in fewer frames in 2 of 3 seeds (RESULTS)
processes: 2           # updates, collection and evaluation over both cores: 1.39x frames/s alone (RESULTS)
max_grad_norm: 1.0
eval:
  num_envs: 16
