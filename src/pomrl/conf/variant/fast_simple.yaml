# @package _global_
# The recipe's preset against the rule-based SimpleAgent: pomrl/conf/variant/recipe.yaml, k and budget below; long runs
# go in pieces with resume= (docs/results.md, "The recipe").
defaults:
  - recipe
  - override /opp: simple
  - _self_
k: 0                      # demonstrator workers (see docs/results.md for k = 1)
rollouts: 75              # MCTS rollouts per demonstrator move (when k > 0)
total_frames: 0           # no frame limit: the budget is wall time
time_limit_s: 3600        # one hour per piece; continue with resume=<run dir> time_limit_s=<total>
