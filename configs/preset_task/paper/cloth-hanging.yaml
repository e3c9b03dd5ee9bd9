# Cloth-Hanging, paper appendix table: 100 envs x 100 steps = 10k frames per batch, 5M frames.
num_envs: 100
total_frames: 5000000
minibatch_size: 200
