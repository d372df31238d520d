# @package _global_
# PI-A3C, 1 demonstrator at 75 rollouts, with the recipe (pomrl/conf/variant/recipe.yaml)
defaults:
  - recipe
  - _self_
k: 1                      # demonstrator workers
rollouts: 75              # MCTS rollouts per demonstrator move
