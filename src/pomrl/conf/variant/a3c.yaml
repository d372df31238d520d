# @package _global_
# plain A3C: no demonstrator worker (the same loss as PI-A3C without the imitation term)
algo:
  name: a3c               # pomrl/conf/algo/a3c.yaml: pi_a3c's settings under the a3c name
k: 0                      # demonstrator workers
