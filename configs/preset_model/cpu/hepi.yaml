# HEPi at CPU size: at the paper's size (ori_dim 16, hidden 64) a forward + backward of 1000 graphs
# takes 2-3 s on 2 cores in float32 (docs/RESULTS.md, Networks); this size is about 8x cheaper.
model:
  options:
    ori_dim: 8
    hidden: 32
