# Rigid-Sliding, paper appendix table: 1000 envs x 100 steps = 100k frames per batch, 20M frames.
# every value of this table is the schema's default (hepi/rl/config.py, TrainConfig)
