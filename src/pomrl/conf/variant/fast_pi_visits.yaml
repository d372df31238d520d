# @package _global_
# Issue 12 option on PI-A3C (fast_pi_r75: the recipe, 1 demonstrator at 75 rollouts): imitate the root's visit distribution (Expert Iteration / AlphaZero) instead of the chosen action
defaults:
  - fast_pi_r75
  - _self_
algo:
  imitation_target: visits  # the root visit distribution (paper: the chosen action)
  imitation_temperature: 1.0  # visits^(1/T): the raw distribution (the default)
