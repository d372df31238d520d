# @package _global_
# Issue 12 option on PI-A3C (fast_pi_r75: the recipe, 1 demonstrator at 75 rollouts): the ad-hoc demonstrator: the planner acts only in dangerous states
defaults:
  - fast_pi_r75
  - _self_
demo:
  trigger: danger         # the planner acts only where a bomb, flames or the opponent can reach the learner (paper: always)
