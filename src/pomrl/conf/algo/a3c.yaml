# plain A3C (Mnih et al. 2016) with the paper's settings: the same loss as pi_a3c without demonstrators (k must be 0)
defaults:
  - pi_a3c
  - _self_

name: a3c                 # a3c (requires k=0) | pi_a3c
