# @package _global_
# PI-A3C, 1 demonstrator at 150 rollouts, with the hinge family's setting (pomrl/conf/variant/hinge.yaml)
defaults:
  - hinge
  - _self_
k: 1                      # demonstrator workers
rollouts: 150             # MCTS rollouts per demonstrator move
