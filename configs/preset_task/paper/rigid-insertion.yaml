# Rigid-Insertion, paper appendix table: 1000 envs x 100 steps, 20M frames.
trust_region:
  coef: 1.0
  cov_bound: 0.0025
