# @package _global_
# plain A3C, with the paper's setting (pomrl/conf/variant/paper.yaml)
defaults:
  - paper
  - _self_
k: 0                      # demonstrator workers
rollouts: 75              # MCTS rollouts per demonstrator move
