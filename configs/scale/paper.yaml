# @package _global_
# scale=paper: the paper's settings (preset=paper: its frames, batch sizes and networks), seeds and tasks.
defaults:
  - override /preset: paper
scale: paper
