name: empn
options:
  ori_dim: 16
  hidden: 64
  init_std: 1.0          # initial policy std (softplus offset)
  precision: float32     # or bfloat16: mixed precision convolutions and MLPs
