# @package _global_
# Issue 12 option on PI-A3C (fast_pi_r75: the recipe, 1 demonstrator at 75 rollouts): demonstration replay: every worker imitates the demonstrators' last 20,000 pairs
defaults:
  - fast_pi_r75
  - _self_
algo:
  demo_replay: 20000      # a shared buffer of the demonstrators' last 20,000 (obs, planner action) pairs (paper: 0)
