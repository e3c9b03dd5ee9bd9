name: gnn
options:
  hidden: 64
  init_std: 1.0          # initial policy std (softplus offset)
