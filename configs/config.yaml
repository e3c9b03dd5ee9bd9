# hepi train: the base configuration. Pick groups with task=, model=, algo=, preset=; override
# any key (e.g. seed=3 num_envs=256 algo.cov_bound=0.0025); sweep with -m seed=0,1,2.
defaults:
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

seed: 0
device: cpu
threads: null            # torch CPU threads (null: torch's default)
shards: 1                # minibatch updates in this many shards on worker threads (CPU; 2 on 2 cores)
keep_freed_memory: true  # glibc keeps freed memory for reuse: no page faults on large tensors
num_envs: 1000
rollout_steps: 100       # env steps per iteration and env (a multiple of the horizon)
total_frames: 20000000
max_minutes: null        # wall-clock budget of this invocation (a resume gets it afresh); null: none
epochs: 5
minibatch_size: 1000
lr_actor: 3.0e-4
lr_critic: 3.0e-4
adam_eps: 1.0e-5
critic_coef: 0.5
value_clip: 0.2          # null: no value clipping
max_grad_norm: null      # null: no gradient clipping
gamma: 0.99
lam: 0.95
trust_region:            # TRPL's per-task projection settings (read by algo=trpl)
  mean_bound: 0.05
  cov_bound: 0.001
  coef: 4.0
critic:
  hidden: 64
normalizer:
  floor: 0.1             # lower bound of the running RMS of each vector feature
  noise_std: 0.0         # Gaussian noise on normalized inputs in training
eval:
  every: 10              # iterations between evaluations (0: only at the end)
  num_envs: 1000
  seed: 1000003
checkpoint_every: 1
tensorboard: true
runs_root: runs
resume: null             # a run directory to continue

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
        exclude_keys: [experiment, scale, ablation, runs_root, device, threads, shards, keep_freed_memory,
                       tensorboard, max_minutes, total_frames]
  output_subdir: .hydra
