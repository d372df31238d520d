# @package _global_
# The recipe (issue 11): what learns on 2 cores. Every deviation from the paper (pomrl/conf/variant/paper.yaml) is here,
# each with its own row in docs/results.md's ablation table. Used by fast_*. k and the opponent are left free.
algo:
  name: pi_a3c            # with k = 0 exactly A3C
  gamma: 0.999            # the paper's discount
  lr: 5.0e-4              # paper 1e-4; our updates average 320 frames (32 games x t_max 10), not 5-20
  entropy_coeff: 0.01     # the paper's entropy weight
  demo_share: 0.0         # no down-weighting of the demonstrator (paper family: k / 24)
model:
  action_filter: safe     # DEVIATION: the safe-action filter (pomrl.agents.safe_random's mask) in the policy
demo:
  opponent_model: ${opp.name}  # DEVIATION: the demonstrator's search models the real opponent's policy
  action_filter: safe     # the demonstrator moves within the same filter (needed with model.action_filter=safe)
env:
  start_mode: random_corners  # paper: random corners
  tie_mode: paper         # paper: every tie -1
eval_modes: [sample, greedy]  # the sampled policy gives the eval: contract line (greedy loops; both in eval.json)
