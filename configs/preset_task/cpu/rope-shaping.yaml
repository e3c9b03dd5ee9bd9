# Rope-Shaping on a 2-core CPU: 16 envs x 200 steps = 3200 frames per batch. Its returns are about
# -5000 an episode (the shape descriptor's squared error); reward_scale brings the critic's targets
# near those of the other tasks (Adam moves a critic's outputs by about lr per step), and the
# trust-region coefficient is rope-closing's (docs/notes/rope-shaping.md).
num_envs: 16
rollout_steps: 200
total_frames: 400000
max_minutes: 90
minibatch_size: 200
epochs: 3              # 1.63x frames/s over 5, the same 200-scene return and shape error at 192k frames (RESULTS)
processes: 2           # updates, collection and evaluation over both cores: 1.39x frames/s alone (RESULTS)
max_grad_norm: 1.0
reward_scale: 0.001
eval:
  num_envs: 16
trust_region:
  cov_bound: 0.0025
