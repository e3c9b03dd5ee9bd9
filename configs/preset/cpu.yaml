# @package _global_
# Sized for a 2-core laptop CPU; per-task values in preset/cpu/<task>.yaml.
threads: 2
eval:
  every: 5
  num_envs: 100
