# @package _global_
# The hinge family (issue 11): the recipe (pomrl/conf/variant/recipe.yaml) with no filter when acting. The filter's
# verdicts are a training label only: a hinge pushes every unsafe logit below the safe ones, on every worker's
# states. Used by hinge_a3c and hinge_pi_r75; measured in docs/results.md ("Figure 3a at
# the preset's 20 minutes, the hinge family").
defaults:
  - recipe
  - _self_
model:
  action_filter: none     # the policy acts unfiltered, in training and evaluation (as the paper; the recipe filters)
  danger_planes: 10       # DEVIATION from the paper: 10 more input planes, the cells the known bombs/flames make deadly after 1..10 steps
algo:
  safety_coeff: 1.0       # DEVIATION: weight of the hinge on the filter's unsafe actions (pomrl.objectives.unsafe_hinge), every worker
  safety_margin: 10.0     # the hinge's margin: each unsafe logit pushed 10 below the log-sum-exp of the safe ones
demo:
  acting: learner         # DEVIATION: the worker's policy plays, the planner labels every state it visits (DAgger)
