# @package _global_
# experiment=algo: does TRPL train more stably than PPO? HEPi and the Transformer with TRPL and with
# PPO over the paper's grid (clip_eps 0.1 / 0.2 / 0.3 / 0.5, with and without annealing; its
# appendix). The paper picks the best PPO arm on these seeds, then runs it on 5 more seeds:
#   hepi train -m experiment=algo scale=paper experiment.arm=<best> 'seed=range(5,10)'
# Its figure has three tasks; its text names cloth-hanging and the 2D tasks: we take rigid-sliding,
# rope-closing and cloth-hanging.
defaults:
  - _self_
  - /scale: cpu

scale: cpu                # replaced by the scale's own; lets the sweep below resolve in this file

experiment:
  name: algo
  cell: [experiment.arm]
  evals: []
  arm: trpl               # the algorithm of a run: one of arms (swept below)
  arms:                   # algo settings by name (trpl as configs/algo/trpl.yaml)
    trpl: {name: trpl, kind: kl, mean_bound: "${trust_region.mean_bound}", cov_bound: "${trust_region.cov_bound}",
           trust_region_coef: "${trust_region.coef}", entropy_coef: 0.005}
    ppo-0.1: {name: ppo, clip_eps: 0.1, anneal_clip_eps: false, entropy_coef: 0.005}
    ppo-0.2: {name: ppo, clip_eps: 0.2, anneal_clip_eps: false, entropy_coef: 0.005}
    ppo-0.3: {name: ppo, clip_eps: 0.3, anneal_clip_eps: false, entropy_coef: 0.005}
    ppo-0.5: {name: ppo, clip_eps: 0.5, anneal_clip_eps: false, entropy_coef: 0.005}
    ppo-0.1-anneal: {name: ppo, clip_eps: 0.1, anneal_clip_eps: true, entropy_coef: 0.005}
    ppo-0.2-anneal: {name: ppo, clip_eps: 0.2, anneal_clip_eps: true, entropy_coef: 0.005}
    ppo-0.3-anneal: {name: ppo, clip_eps: 0.3, anneal_clip_eps: true, entropy_coef: 0.005}
    ppo-0.5-anneal: {name: ppo, clip_eps: 0.5, anneal_clip_eps: true, entropy_coef: 0.005}
  sweep:
    smoke: {task: rigid-sliding, model: hepi, experiment.arm: "trpl,ppo-0.2", seed: "0,1"}
    cpu: {task: rigid-sliding, model: "hepi,transformer", experiment.arm: "trpl,ppo-0.1,ppo-0.2,ppo-0.3,ppo-0.5",
          seed: "0,1"}
    paper: {task: "rigid-sliding,rope-closing,cloth-hanging", model: "hepi,transformer",
            experiment.arm: "trpl,ppo-0.1,ppo-0.2,ppo-0.3,ppo-0.5,ppo-0.1-anneal,ppo-0.2-anneal,ppo-0.3-anneal,ppo-0.5-anneal",
            seed: "range(5)"}

algo: ${experiment.arms[${experiment.arm}]}

hydra:
  sweep:
    dir: ${runs_root}/${experiment.name}-${scale}
    subdir: ${hydra.job.override_dirname}
  sweeper:
    params: ${experiment.sweep.${scale}}
