# @package _global_
# PI-A3C of the hinge family (hinge_pi_r75: 1 demonstrator at 75 rollouts labelling the learner's states) with safe
# rollouts: the searcher's rollout moves are safe_random's, so a rollout after its own bomb does not walk into the
# blast, and the robust child's ties drawn at random (safe rollouts back up flat values in most quiet states, where
# the first action, Stop, would win every tie); docs/mcts.md "Safe rollouts", docs/results.md "Safe rollouts in the
# hinge family"
defaults:
  - hinge_pi_r75
  - _self_
demo:
  rollout_policy: safe_random  # DEVIATION from the paper (random rollouts): the searcher's rollout moves are safe_random's
  tie_break: random            # DEVIATION: the robust child's ties drawn uniformly (default first: the lowest action)
