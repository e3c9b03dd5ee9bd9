task:
  id: cloth-hanging
  options: {}
model:
  name: transformer
  options:
    hidden: 32
    init_std: 1.0
algo:
  name: trpl
  kind: kl
  mean_bound: 0.05
  cov_bound: 0.001
  trust_region_coef: 4.0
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
total_frames: 400000
max_minutes: 600.0
epochs: 5
minibatch_size: 800
lr_actor: 0.0003
lr_critic: 0.0003
lr_anneal: true
adam_eps: 1.0e-05
critic_coef: 0.5
value_clip: 0.2
max_grad_norm: null
reward_scale: 1.0
gamma: 0.99
lam: 0.95
trust_region:
  mean_bound: 0.05
  cov_bound: 0.001
  coef: 4.0
critic:
  hidden: 64
normalizer:
  floor: 0.1
  noise_std: 0.0
eval:
  every: 5
  num_envs: 16
  seed: 1000003
  finalists: 0
  final_num_envs: 64
  final_seed: 2000003
checkpoint_every: 1
tensorboard: true
runs_root: runs
resume: null
experiment:
  name: main
  cell: []
  evals: []
  sweep:
    smoke:
      task: rigid-sliding
      model: hepi,transformer
      seed: 0,1
    cpu:
      task: rigid-sliding,rope-closing
      model: hepi,empn,transformer
      seed: 0,1,2
    paper:
      task: rigid-sliding,rigid-pushing,rigid-insertion,rigid-insertion-two-agents,rope-closing,rope-shaping,cloth-hanging
      model: hepi,empn,transformer
      seed: range(10)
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
