# @package _global_
# One run, evaluated WITHOUT any filter, vs Static (issue 11): the recipe's filtered A3C (fast_static) teaches, online,
# a student head that acts without the filter. Every worker adds the student's term: its cross-entropy to the acting
# (filtered) policy plus the hinge on the filter's unsafe actions (pomrl.objectives.a3c.student_loss, pomrl.distill's
# objective), with 10 danger planes as inputs; the run's evaluations play the student (eval_head=student).
# docs/results.md, "The filter as a teacher in one run": one seed, +0.37 after 60 minutes (its teacher is held back);
# the two-stage `make unfiltered` (+0.84 +- 0.04) stays the way to an unfiltered agent.
defaults:
  - fast_static
  - _self_
time_limit_s: 3600        # 60 minutes of wall time (the issue's budget vs Static)
model:
  danger_planes: 10       # DEVIATION: 10 more input planes (pomrl.features.danger), as pomrl.distill's students
  student_head: true      # DEVIATION: a second policy head on the hidden layer: the one the evaluations play
algo:
  student_coeff: 1.0      # weight of the student's term (cross-entropy + hinge), on every worker
  student_margin: 10.0    # the hinge's margin (pomrl.distill's default): each unsafe logit 10 below the safe ones
eval_head: student        # the evaluations (eval.json, the eval: line) play the student head, with no filter
