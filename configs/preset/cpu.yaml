# @package _global_
# Sized for a 2-core laptop CPU; per-task values in preset_task/cpu/<task>.yaml, per-model values
# in preset_model/cpu/<model>.yaml.
threads: 1              # torch threads; 1 is fastest when the 2 cores are shared
eval:
  every: 5
