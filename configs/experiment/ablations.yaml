# @package _global_
# experiment=ablations: which design choices matter? One study per run of the command, picked
# with ablation=NAME (its own sweep directory, runs/ablations-<study>-<scale>):
#   ori_dim       orientation grid 8 / 16 / 24 (HEPi, 3D tasks)
#   mp_steps      message-passing steps 2 / 3 / 4 (HEPi, EMPN)
#   knn_k         kNN k of the object graph 3 / 5 / 10 (HEPi)
#   vn_k          MPNN + VN_local with k = 1 / 3 / 5 / 10 object neighbours per actuator (insertion)
#   vn_k_rope     the same with k = 1 / 10 / 20 / 50 (rope-shaping, 80 nodes)
#   attention     HEPi and EMPN with and without attention as the aggregation
#   cloth_spaces  cloth-hanging's hanger-orientation sample spaces, full to fixed
#   for s in ori_dim mp_steps knn_k vn_k vn_k_rope attention cloth_spaces; do
#     hepi train -m experiment=ablations ablation=$s scale=cpu; done
defaults:
  - _self_
  - /scale: cpu

scale: cpu                # replaced by the scale's own; lets the sweep below resolve in this file
ablation: ori_dim         # the study (one of experiment.studies)

experiment:
  name: ablations
  cell: ${experiment.studies.${ablation}.cell}
  evals: []
  studies:                # per study: the cell key(s) and, per scale, the sweep (Hydra's syntax)
    ori_dim:
      cell: [model.options.ori_dim]
      sweep:
        smoke: {task: rigid-insertion, model: hepi, model.options.ori_dim: "4,8", seed: "0"}
        cpu: {task: rigid-insertion, model: hepi, model.options.ori_dim: "8,16,24", seed: "0,1"}
        paper: {task: "rigid-insertion,rigid-insertion-two-agents,cloth-hanging", model: hepi,
                model.options.ori_dim: "8,16,24", seed: "range(5)"}
    mp_steps:
      cell: [model.options.num_layers]
      sweep:
        smoke: {task: rigid-sliding, model: "hepi,empn", +model.options.num_layers: "2,3", seed: "0"}
        cpu: {task: rigid-insertion, model: "hepi,empn", +model.options.num_layers: "2,3,4", seed: "0,1"}
        paper: {task: "rigid-insertion,rigid-insertion-two-agents,rope-shaping", model: "hepi,empn",
                +model.options.num_layers: "2,3,4", seed: "range(5)"}
    knn_k:
      cell: [model.options.k]
      sweep:
        smoke: {task: rigid-sliding, model: hepi, +model.options.k: "3,5", seed: "0"}
        cpu: {task: rigid-insertion, model: hepi, +model.options.k: "3,5,10", seed: "0,1"}
        paper: {task: "rigid-insertion,rigid-insertion-two-agents,rope-shaping", model: hepi,
                +model.options.k: "3,5,10", seed: "range(5)"}
    vn_k:
      cell: [model.options.vn_k]
      sweep:
        smoke: {task: rigid-insertion, model: vn-local, +model.options.vn_k: "1,3", seed: "0"}
        cpu: {task: rigid-insertion, model: vn-local, +model.options.vn_k: "1,3,5,10", seed: "0,1"}
        paper: {task: "rigid-insertion,rigid-insertion-two-agents", model: "vn-local",
                +model.options.vn_k: "1,3,5,10", seed: "range(8)"}
    vn_k_rope:
      cell: [model.options.vn_k]
      sweep:
        smoke: {task: rope-shaping, model: vn-local, +model.options.vn_k: "1,10", seed: "0"}
        cpu: {task: rope-shaping, model: vn-local, +model.options.vn_k: "1,10,20,50", seed: "0,1"}
        paper: {task: rope-shaping, model: vn-local, +model.options.vn_k: "1,10,20,50", seed: "range(8)"}
    attention:
      cell: []
      sweep:
        smoke: {task: rigid-sliding, model: "hepi,hepi-attention", seed: "0"}
        cpu: {task: rigid-sliding, model: "hepi,hepi-attention,empn,empn-attention", seed: "0,1"}
        paper:
          task: rigid-sliding,rigid-pushing,rigid-insertion,rigid-insertion-two-agents,rope-closing,rope-shaping,cloth-hanging
          model: hepi,hepi-attention,empn,empn-attention
          seed: range(10)
    cloth_spaces:
      cell: [task.options.hanger_orientation]
      sweep:
        smoke: {task: cloth-hanging, model: hepi, +task.options.hanger_orientation: "full,fixed", seed: "0"}
        cpu: {task: cloth-hanging, model: "hepi,transformer",
              +task.options.hanger_orientation: "full,half,quarter,fixed", seed: "0,1"}
        paper: {task: cloth-hanging, model: "hepi,empn,transformer,gnn,heterognn",
                +task.options.hanger_orientation: "full,half,quarter,eighth,fixed", seed: "range(10)"}

hydra:
  sweep:
    dir: ${runs_root}/${experiment.name}-${ablation}-${scale}
    subdir: ${hydra.job.override_dirname}
  sweeper:
    params: ${experiment.studies.${ablation}.sweep.${scale}}
