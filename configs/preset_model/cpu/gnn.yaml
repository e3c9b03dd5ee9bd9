# gnn at CPU size
model:
  options:
    hidden: 32
