task:
  id: rigid-sliding
  options: {}
model:
  name: transformer
  options:
    hidden: 32
    init_std: 1.0
    mean_init: 0.01
algo:
  name: trpl
  kind: kl
  mean_bound: 0.05
  cov_bound: 0.005
  trust_region_coef: 4.0
  entropy_coef: 0.005
seed: 1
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
max_minutes: 170.0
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
experiment: null
scale: null
ablation: null
