# @package _global_
# PI-A3C, 3 demonstrators at 150 rollouts (Figure 3c), with the recipe (pomrl/conf/variant/recipe.yaml)
defaults:
  - recipe
  - _self_
k: 3                      # demonstrator workers
rollouts: 150             # MCTS rollouts per demonstrator move
