# Rope-Closing, paper appendix table: 200 envs x 200 steps = 40k frames per batch, 4M frames;
# gradient clipping for rope tasks (ref).
num_envs: 200
rollout_steps: 200
total_frames: 4000000
minibatch_size: 200
max_grad_norm: 1.0
