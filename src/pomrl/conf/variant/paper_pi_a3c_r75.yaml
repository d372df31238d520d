# @package _global_
# PI-A3C, 1 demonstrator at 75 rollouts, with the paper's setting (pomrl/conf/variant/paper.yaml)
defaults:
  - paper
  - _self_
k: 1                      # demonstrator workers
rollouts: 75              # MCTS rollouts per demonstrator move
