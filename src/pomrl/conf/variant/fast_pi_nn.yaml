# @package _global_
# PI-A3C-NN (Figure 4): 1 demonstrator at 75 rollouts whose rollouts follow the policy head, with recipe.yaml's settings
defaults:
  - recipe
  - _self_
k: 1                      # demonstrator workers
rollouts: 75              # MCTS rollouts per demonstrator move
demo:
  rollout_policy: network # rollouts biased by the policy head (paper: PI-A3C-NN)
