# @package _global_
# scale=cpu: the CPU preset (sized for a 2-core machine, a wall-clock budget per run), fewer
# seeds and tasks than the paper (each experiment says which).
defaults:
  - override /preset: cpu
scale: cpu
