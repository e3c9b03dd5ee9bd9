# Cloth-Hanging on a 2-core CPU: 32 envs x 100 steps = 3200 frames per batch, minibatch 800 (the
# 5 epochs make 20 gradient steps per batch); at 8 envs (minibatch 200) the policy carried the cloth
# away from the hanger (docs/RESULTS.md, Learning). The budget ends the run: 117 minutes of training
# and evaluation, then the final selection of best.pt (the 4 best 16-scene evaluations' checkpoints
# and the final policy, each on 64 other scenes: about 2.5 minutes; hepi.rl.selection), 120 in all.
num_envs: 32
rollout_steps: 100
total_frames: 1000000
max_minutes: 117
minibatch_size: 800
epochs: 5
eval:
  num_envs: 16
  finalists: 4
  final_num_envs: 64
trust_region:
  coef: 4.0
  cov_bound: 0.001
