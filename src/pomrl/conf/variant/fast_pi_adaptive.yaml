# @package _global_
# Issue 12 option on PI-A3C (fast_pi_r75: the recipe, 1 demonstrator at 75 rollouts): the dynamic rollout budget: more rollouts near bombs and the opponent, same mean
defaults:
  - fast_pi_r75
  - _self_
demo:
  budget: adaptive        # dangerous moves get adaptive_ratio x the rollouts of quiet ones, mean 75 (paper: fixed)
