# @package _global_
# Issue 12 option on PI-A3C (fast_pi_r75: the recipe, 1 demonstrator at 75 rollouts): imitate softmax(Q / 0.1) of the root's values instead of the chosen action
defaults:
  - fast_pi_r75
  - _self_
algo:
  imitation_target: values  # softmax of the root Q values (paper: the chosen action)
  imitation_temperature: 0.1  # T of softmax(Q/T), as in the pilots p6, p7, p9, r5
