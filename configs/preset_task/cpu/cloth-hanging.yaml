# Cloth-Hanging on a 2-core CPU: 32 envs x 100 steps = 3200 frames per batch, minibatch 800 (the
# 5 epochs make 20 gradient steps per batch); at 8 envs (minibatch 200) the policy carried the cloth
# away from the hanger (docs/RESULTS.md, Learning). The 120-minute budget ends the run (about 450k
# frames at 63 frames/s).
num_envs: 32
rollout_steps: 100
total_frames: 1000000
max_minutes: 120
minibatch_size: 800
epochs: 5
eval:
  num_envs: 16
trust_region:
  coef: 4.0
  cov_bound: 0.001
