# HEPi at CPU size: a forward + backward of 1000 graphs at the paper's size takes ~1 s on 2 cores.
model:
  options:
    ori_dim: 8
    hidden: 32
