name: ppo
clip_eps: 0.2
anneal_clip_eps: false
entropy_coef: 0.005
