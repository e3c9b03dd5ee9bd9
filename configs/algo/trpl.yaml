name: trpl
kind: kl                 # kl | w2 | frobenius
mean_bound: 0.05
cov_bound: 0.001
trust_region_coef: 4.0
entropy_coef: 0.005
