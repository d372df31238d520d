# @package _global_
# Issue 12 option on PI-A3C (fast_pi_r75: the recipe, 1 demonstrator at 75 rollouts): the search models the opponent by a network trained online on its moves, not told its kind
defaults:
  - fast_pi_r75
  - _self_
demo:
  opponent_model: learned # the tree opponent acts from a network trained on the real opponent's moves (recipe: opp.name)
