# @package _global_
# The recipe's preset against Static (filtered A3C; `make train` until 2026-12-24, now variant=fast_student_15min,
# which this preset teaches): pomrl/conf/variant/recipe.yaml, k and budget below.
# Measured in docs/results.md ("The recipe"); the paper's own setting is `variant=paper_pi_a3c_r75`.
defaults:
  - recipe
  - override /opp: static
  - _self_
k: 0                      # demonstrator workers (see docs/results.md for k = 1)
rollouts: 75              # MCTS rollouts per demonstrator move (when k > 0)
total_frames: 0           # no frame limit: the budget is wall time
time_limit_s: 900         # 15 minutes of wall time
