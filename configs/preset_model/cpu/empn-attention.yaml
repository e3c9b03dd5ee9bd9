# empn-attention at CPU size (the size of the cpu preset's HEPi: ori_dim 8, hidden 32), so models compare at one size.
model:
  options:
    ori_dim: 8
    hidden: 32
