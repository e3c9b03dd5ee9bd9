# @package _global_
# experiment=main: does HEPi (heterogeneous + equivariant) beat EMPN (equivariant only) and the
# Transformer? HEPi, EMPN and Transformer with TRPL on the tasks: final IQM return and success with
# 95% CIs, learning curves (the paper's main figure).
#   hepi train -m experiment=main scale=cpu      (scale: smoke | cpu | paper; docs/EXPERIMENTS.md)
defaults:
  - _self_
  - /scale: cpu           # the default scale; scale=smoke|paper picks another (configs/scale/)

scale: cpu                # replaced by the scale's own; lets the sweep below resolve in this file

experiment:
  name: main
  cell: []                # config keys that, with task, model and algo, make a cell of the report
  evals: []               # hepi eval runs after training (none: the run's own final evaluation)
  sweep:                  # per scale, in Hydra's sweep syntax (a,b,c  range(n)  choice(...))
    smoke: {task: rigid-sliding, model: "hepi,transformer", seed: "0,1"}
    cpu: {task: "rigid-sliding,rope-closing", model: "hepi,empn,transformer", seed: "0,1,2"}
    paper:
      task: rigid-sliding,rigid-pushing,rigid-insertion,rigid-insertion-two-agents,rope-closing,rope-shaping,cloth-hanging
      model: hepi,empn,transformer
      seed: range(10)

hydra:
  sweep:
    dir: ${runs_root}/${experiment.name}-${scale}   # fixed: a re-run resumes each run from its last.pt
    subdir: ${hydra.job.override_dirname}
  sweeper:
    params: ${experiment.sweep.${scale}}
