# @package _global_
# scale=cpu: the CPU preset (sized for a 2-core machine), fewer seeds and tasks than the paper (each
# experiment says which), and one frame budget per task for every model and experiment: the paper
# compares models at equal frames (its curves are against frames), and the preset's max_minutes stays
# as a cap. Each budget is past where HEPi reached its target with the CPU preset (docs/RESULTS.md,
# Learning: sliding 80% by 224k frames, rope-closing 100% by 144k, pushing 40% at 1.22M).
defaults:
  - override /preset: cpu
scale: cpu
total_frames: ${experiment.frames.${task.id}}
processes: 1           # one process per job, the rates the costs are measured at (the cloth preset's
                        # 2 would crowd jobs run side by side: hydra/launcher=joblib)
experiment:
  frames:
    rigid-sliding: 320000
    rigid-pushing: 1600000
    rigid-insertion: 960000
    rigid-insertion-two-agents: 640000
    rope-closing: 160000
    rope-shaping: 192000
    cloth-hanging: 400000
