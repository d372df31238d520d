# @package _global_
# The control of hinge_pi_r75 (pomrl/conf/variant/hinge.yaml): the same worker, labels and losses, but no search.
# The demonstrator worker's label is a uniform draw among the safe filter's actions (Bomb included wherever it is
# safe): does the planner give more than "keep some safe bombing in the policy"? docs/results.md, "Figure 3a at the
# preset's 20 minutes, the hinge family"
defaults:
  - hinge
  - _self_
k: 1                      # demonstrator workers (the labelling worker)
rollouts: 75              # unused: the safe_random labeller runs no search
demo:
  planner: safe_random    # CONTROL: the label is a uniform draw among the safe actions, no search (uct = hinge_pi_r75)
