# Cloth-Hanging on a 2-core CPU: 32 envs x 100 steps = 3200 frames per batch, minibatch 800 (the
# 5 epochs make 20 gradient steps per batch); at 8 envs (minibatch 200) the policy carried the cloth
# away from the hanger (docs/notes/cloth-hanging.md). Updates over both cores (processes=2: about 105
# frames/s, where one process gives 71) and learning rates that decay to 0 over the 720k frames
# that fit the 120-minute budget (lr_anneal); a second run beside this one halves its frames.
num_envs: 32
total_frames: 720000
max_minutes: 120
minibatch_size: 800
processes: 2
lr_anneal: true
eval:
  num_envs: 16
