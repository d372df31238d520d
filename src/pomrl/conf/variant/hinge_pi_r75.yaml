# @package _global_
# PI-A3C, 1 demonstrator at 75 rollouts, with the hinge family's setting (pomrl/conf/variant/hinge.yaml)
defaults:
  - hinge
  - _self_
k: 1                      # demonstrator workers
rollouts: 75              # MCTS rollouts per demonstrator move
