name: heterognn
options:
  hidden: 64
  init_std: 1.0          # initial policy std (softplus offset)
  mean_init: 1.0         # scale of the mean layer's initial weights (0.01: near-zero initial mean actions)
