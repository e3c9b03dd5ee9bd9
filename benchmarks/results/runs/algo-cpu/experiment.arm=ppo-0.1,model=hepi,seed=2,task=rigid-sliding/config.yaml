task:
  id: rigid-sliding
  options: {}
model:
  name: hepi
  options:
    ori_dim: 8
    hidden: 32
    init_std: 1.0
    precision: float32
algo:
  name: ppo
  clip_eps: 0.1
  anneal_clip_eps: false
  entropy_coef: 0.005
seed: 2
device: cpu
autocast: false
backend: mujoco
warp_device: null
threads: 1
shards: 1
processes: 1
keep_freed_memory: true
num_envs: 32
rollout_steps: 100
total_frames: 320000
max_minutes: 600.0
epochs: 2
minibatch_size: 128
lr_actor: 0.001
lr_critic: 0.001
lr_anneal: false
adam_eps: 1.0e-05
critic_coef: 0.5
value_clip: null
max_grad_norm: null
reward_scale: 1.0
gamma: 0.99
lam: 0.95
trust_region:
  mean_bound: 0.05
  cov_bound: 0.005
  coef: 4.0
critic:
  hidden: 64
normalizer:
  floor: 0.1
  noise_std: 0.0
eval:
  every: 5
  num_envs: 50
  seed: 1000003
  finalists: 0
  final_num_envs: 64
  final_seed: 2000003
checkpoint_every: 1
tensorboard: true
runs_root: runs
resume: null
experiment:
  name: algo
  cell:
  - experiment.arm
  evals: []
  arm: ppo-0.1
  arms:
    trpl:
      name: trpl
      kind: kl
      mean_bound: 0.05
      cov_bound: 0.005
      trust_region_coef: 4.0
      entropy_coef: 0.005
    ppo-0.1:
      name: ppo
      clip_eps: 0.1
      anneal_clip_eps: false
      entropy_coef: 0.005
    ppo-0.2:
      name: ppo
      clip_eps: 0.2
      anneal_clip_eps: false
      entropy_coef: 0.005
    ppo-0.3:
      name: ppo
      clip_eps: 0.3
      anneal_clip_eps: false
      entropy_coef: 0.005
    ppo-0.5:
      name: ppo
      clip_eps: 0.5
      anneal_clip_eps: false
      entropy_coef: 0.005
    ppo-0.1-anneal:
      name: ppo
      clip_eps: 0.1
      anneal_clip_eps: true
      entropy_coef: 0.005
    ppo-0.2-anneal:
      name: ppo
      clip_eps: 0.2
      anneal_clip_eps: true
      entropy_coef: 0.005
    ppo-0.3-anneal:
      name: ppo
      clip_eps: 0.3
      anneal_clip_eps: true
      entropy_coef: 0.005
    ppo-0.5-anneal:
      name: ppo
      clip_eps: 0.5
      anneal_clip_eps: true
      entropy_coef: 0.005
  sweep:
    smoke:
      task: rigid-sliding
      model: hepi
      experiment.arm: trpl,ppo-0.2
      seed: 0,1
    cpu:
      task: rigid-sliding
      model: hepi,transformer
      experiment.arm: trpl,ppo-0.1,ppo-0.2,ppo-0.3,ppo-0.5
      seed: 0,1
    paper:
      task: rigid-sliding,rope-closing,cloth-hanging
      model: hepi,transformer
      experiment.arm: trpl,ppo-0.1,ppo-0.2,ppo-0.3,ppo-0.5,ppo-0.1-anneal,ppo-0.2-anneal,ppo-0.3-anneal,ppo-0.5-anneal
      seed: range(5)
  frames:
    rigid-sliding: 320000
    rigid-pushing: 1600000
    rigid-insertion: 960000
    rigid-insertion-two-agents: 640000
    rope-closing: 160000
    rope-shaping: 192000
    cloth-hanging: 400000
scale: cpu
ablation: null
