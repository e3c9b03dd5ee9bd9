name: vn-local
options:
  ori_dim: 16
  hidden: 64
