name: trpl
kind: kl                 # kl | w2 | frobenius
mean_bound: ${trust_region.mean_bound}
cov_bound: ${trust_region.cov_bound}
trust_region_coef: ${trust_region.coef}
entropy_coef: 0.005
