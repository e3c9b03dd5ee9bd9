# hepi train: pick groups with task=, model=, algo=, preset=; override any key (e.g. seed=3
# num_envs=256 algo.cov_bound=0.0025); sweep with -m seed=0,1,2. Every key, its type, default and
# meaning: hepi/rl/config.py (the schema below; hepi train --help prints the composed values).
defaults:
  - hepi_schema           # hepi.rl.config.TrainConfig: types, defaults and bounds of every key
  - task: rigid-sliding
  - model: hepi
  - algo: trpl
  - _self_
  - preset: paper
  # per-task values of the preset (configs/preset_task/<preset>/<task>.yaml), when there are any
  - optional preset_task@_global_: ${preset}/${task}
  # per-model values of the preset (configs/preset_model/<preset>/<model>.yaml), when there are any
  - optional preset_model@_global_: ${preset}/${model}
  # a paper experiment (configs/experiment/<name>.yaml: its sweep, with scale=smoke|cpu|paper);
  # run one with: hepi train -m experiment=main scale=cpu (docs/EXPERIMENTS.md)
  - experiment: null

hydra:
  run:
    dir: ${hepi_run_dir:${resume},${runs_root},${task.id},${model.name},${algo.name},${seed}}
  sweep:
    dir: ${runs_root}/sweep-${now:%Y%m%d-%H%M%S}
    subdir: ${task.id}-${model.name}-${algo.name}-${seed}
  job:
    chdir: false
    config:
      override_dirname:  # an experiment's run directories: its swept values, not how or where it runs
        exclude_keys: ${hepi_unnamed_keys:}  # the schema's runtime and selector keys (hepi/rl/config.py)
  output_subdir: ${hepi_hydra_subdir:${resume}}  # .hydra; a resume= invocation: .hydra/resume-<time>
