# @package _global_
# experiment=generalization: do the policies generalize to shapes they never saw? HEPi and the
# Transformer trained on {plus}, {plus, star} and {plus, star, pentagon}, each evaluated after
# training on the task's other shapes (eval-shapes=<unseen>.json) beside its own (eval.json).
#   hepi train -m experiment=generalization scale=cpu
defaults:
  - _self_
  - /scale: cpu

scale: cpu                # replaced by the scale's own; lets the sweep below resolve in this file

experiment:
  name: generalization
  cell: [task.options.shapes]
  evals:                  # after training, on the best checkpoint (hepi.eval.experiment)
    - {}                  # the run's own shapes, on its evaluation scenes: eval.json
    - {shapes: [unseen]}  # unseen: the task's shapes that the run did not train on
  sweep:
    smoke: {task: rigid-sliding, model: "hepi,transformer", task.options.shapes: "choice([plus],[plus,star])",
            seed: "0"}
    cpu: {task: rigid-sliding, model: "hepi,transformer",
          task.options.shapes: "choice([plus],[plus,star],[plus,star,pentagon])", seed: "0,1,2"}
    paper: {task: "rigid-sliding,rigid-insertion", model: "hepi,transformer",
            task.options.shapes: "choice([plus],[plus,star],[plus,star,pentagon])", seed: "range(10)"}

task:
  options:
    shapes: [plus]

hydra:
  callbacks:
    evaluate:
      _target_: hepi.eval.experiment.EvaluateAfterTraining
  sweep:
    dir: ${runs_root}/${experiment.name}-${scale}
    subdir: ${hydra.job.override_dirname}
  sweeper:
    params: ${experiment.sweep.${scale}}
