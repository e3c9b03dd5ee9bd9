# Rigid-Insertion-Two-Agents, paper appendix table: 1000 envs x 100 steps, 6M frames.
total_frames: 6000000
trust_region:
  coef: 1.0
  cov_bound: 0.0025
