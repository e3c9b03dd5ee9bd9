# @package _global_
# The paper's appendix tables; per-task values in preset_task/paper/<task>.yaml.
