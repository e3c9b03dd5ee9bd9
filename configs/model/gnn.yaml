name: gnn
options:
  hidden: 64
