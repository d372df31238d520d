# @package _global_
# The paper's own setting (Kartal et al. 2019, appendix), scaled to this machine by one stated rule.
# Paper: 24 one-game A3C workers, k of them demonstrators. Here: `workers` processes x env.num_envs games x t_max.
# Rule: the demonstrators' gradient pushes weigh the paper's share of all pushes, k / 24, through the weight of
# their loss (algo.demo_share, docs/training.md); every hyperparameter below is the paper's. Used by paper_*.
algo:
  name: pi_a3c            # with k = 0 exactly A3C
  gamma: 0.999            # paper: 0.999
  lr: 1.0e-4              # paper: Adam, learning rate 1e-4
  adam_eps: 1.0e-5        # paper: 1e-5
  weight_decay: 1.0e-5    # paper: 1e-5
  value_coeff: 0.5        # paper: lambda_v 0.5
  policy_coeff: 1.0       # paper: lambda_pi 1
  entropy_coeff: 0.01     # paper: lambda_H 0.01
  imitation_coeff: 1.0    # paper: lambda_PI 1
  imitation_target: action  # paper: the chosen action (one-hot cross-entropy)
  a3c_loss_on_demo: true  # paper: the demonstrator worker keeps the A3C loss
  demo_share: ${pomrl_paper_share:${k}}  # the scaling rule: k / 24 (0 when k = 0)
model:
  action_filter: none     # paper: no action filter
  masked_actions: false   # paper: plain softmax over the 6 actions
demo:
  opponent_model: random  # paper: "we simulate all agents as random agents"
  action_filter: none     # paper: vanilla UCT
  trigger: always         # paper: the demonstrator plans every move
  budget: fixed           # paper: a fixed number of rollouts
env:
  start_mode: random_corners  # paper: random corners
  tie_mode: paper         # paper: every tie -1
