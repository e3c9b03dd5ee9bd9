# @package _global_
# experiment=robustness: does HEPi stay good under observation noise and on high-resolution
# objects? HEPi trained on rigid-pushing with low-resolution keypoints and training noise 0.01 (as
# the paper), then evaluated on a grid of position x velocity noise (std in m and m/s, before
# normalization), on low- and high-resolution keypoints: the paper's heat maps. The paper does not
# list its noise levels; these span none to several times the training noise.
#   hepi train -m experiment=robustness scale=cpu
defaults:
  - _self_
  - /scale: cpu

scale: cpu                # replaced by the scale's own; lets the sweep below resolve in this file

experiment:
  name: robustness
  cell: []
  evals: ${experiment.grid.${scale}}
  grid:                   # per scale: every combination is one evaluation (hepi.eval.experiment)
    smoke:
      - {resolution: [low, high], noise_pos: [0.0, 0.02], noise_vel: [0.0]}
    cpu:
      - {resolution: [low, high], noise_pos: [0.0, 0.005, 0.01, 0.02, 0.05], noise_vel: [0.0, 0.05, 0.1, 0.2]}
    paper:
      - {resolution: [low, high], noise_pos: [0.0, 0.005, 0.01, 0.02, 0.05], noise_vel: [0.0, 0.05, 0.1, 0.2]}
  sweep:
    smoke: {task: rigid-pushing, model: hepi, seed: "0,1"}
    cpu: {task: rigid-pushing, model: hepi, seed: "0,1,2"}
    paper: {task: rigid-pushing, model: hepi, seed: "range(10)"}

task:
  options:
    resolution: low
normalizer:
  noise_std: 0.01         # training noise on the normalized inputs (the paper's sigma = 0.01)

hydra:
  callbacks:
    evaluate:
      _target_: hepi.eval.experiment.EvaluateAfterTraining
  sweep:
    dir: ${runs_root}/${experiment.name}-${scale}
    subdir: ${hydra.job.override_dirname}
  sweeper:
    params: ${experiment.sweep.${scale}}
