# @package _global_
# One run, evaluated WITHOUT any filter, vs Static (issue 11): the recipe's filtered A3C (fast_static) teaches, online,
# a student network that acts without the filter. Every worker adds the student's term: its cross-entropy to the
# acting (filtered) policy plus the hinge on the filter's unsafe actions (pomrl.objectives.a3c.student_loss,
# pomrl.distill's objective), with 10 danger planes as inputs; the student has a trunk of its own, so the teacher
# learns as fast_static does; the run's evaluations play the student (eval_head=student).
# docs/results.md, "The filter as a teacher in one run": a student on the teacher's trunk (model.student_trunk=shared)
# reached +0.37 after 60 minutes, its teacher held back; with its own trunk, the figures are in that section.
# `make train` runs this preset for 15 minutes (variant=fast_student_15min).
defaults:
  - fast_static
  - _self_
time_limit_s: 3600        # 60 minutes of wall time (the issue's budget vs Static)
model:
  danger_planes: 10       # DEVIATION: 10 more input planes (pomrl.features.danger), as pomrl.distill's students
  student_head: true      # DEVIATION: a second policy network: the one the evaluations play
  student_trunk: separate # its own trunk on the observation: its term never reaches the acting policy's trunk
algo:
  entropy_coeff: 0.001    # DEVIATION: a tenth of the paper's 0.01: a sharper teacher for the student (results.md "A sharper teacher")
  student_coeff: 1.0      # weight of the student's term (cross-entropy + hinge), on every worker
  student_margin: 10.0    # the hinge's margin (pomrl.distill's default): each unsafe logit 10 below the safe ones
eval_head: student        # the evaluations (eval.json, the eval: line) play the student, with no filter
