name: empn-attention
options:
  ori_dim: 16
  hidden: 64
