# @package _global_
# The front door (`make train`): variant=fast_student (the filtered A3C teaching, online, a student that acts
# WITHOUT any filter; the run's evaluations play the student) on make train's 15-minute budget.
# Measured in docs/results.md ("The front door"); the paper's own setting is `variant=paper_pi_a3c_r75`.
defaults:
  - fast_student
  - _self_
time_limit_s: 900         # 15 minutes of wall time (make train's default budget)
