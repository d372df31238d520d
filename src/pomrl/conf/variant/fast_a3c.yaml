# @package _global_
# plain A3C, with the recipe (pomrl/conf/variant/recipe.yaml)
defaults:
  - recipe
  - _self_
k: 0                      # demonstrator workers
rollouts: 75              # MCTS rollouts per demonstrator move
