# Rigid-Pushing, paper appendix table: 1000 envs x 100 steps, 30M frames, training noise 0.01 (ref).
total_frames: 30000000
normalizer:
  noise_std: 0.01
trust_region:
  coef: 1.0
  cov_bound: 0.0025
