# @package _global_
# A3C fine-tuning of a distilled student (python -m pomrl.distill) with the game reward, acting WITHOUT the
# safe-action filter: the recipe (pomrl/conf/variant/recipe.yaml) against Static, started from init's weights.
#   python -m pomrl.train variant=fast_finetune init=models/a3c_distilled_static.pt time_limit_s=600
# docs/training.md ("Fine-tuning a distilled student"). init's model options must be the ones below.
defaults:
  - recipe
  - override /opp: static
  - _self_
init: required            # give init=<the student to fine-tune> (a distill run dir or .pt, e.g. models/a3c_distilled_static.pt)
k: 0                      # plain A3C: no demonstrator workers (k > 0 works too: the demonstrators then search unfiltered)
rollouts: 75              # MCTS rollouts per demonstrator move (when k > 0)
total_frames: 0           # no frame limit: the budget is wall time
time_limit_s: 900         # 15 minutes of wall time (the command line's time_limit_s= wins)
model:
  action_filter: none     # the student acts with no filter, in training as in evaluation (the recipe's is safe)
  danger_planes: 10       # the student's danger planes (pomrl.distill's default); the env emits them too
demo:
  action_filter: none     # a demonstrator (k > 0) searches with no filter either (the recipe's follows its model)
algo:
  lr: 1.0e-4              # the recipe's 5e-4 / 5: small steps from a policy that already plays
