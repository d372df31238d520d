# pomrl.train config (resolved); command: python -m pomrl.train variant=fast_finetune opp=simple init=runs/search_distill_simple_s1 time_limit_s=2400 eval_every_s=1200 seed=1
env:
  num_envs: 32
  start_mode: random_corners
  tie_mode: paper
  learner_seat: random
  danger_planes: 10
  max_steps: 800
opp:
  name: simple
demo:
  name: mcts
  rollouts: 75
  depth: 25
  c: 1.4142135623730951
  rollout_policy: random
  opponent_model: simple
  trigger: always
  budget: fixed
  adaptive_ratio: 4.0
  action_filter: none
  opp_model_lr: 0.01
  opp_model_steps: 4
algo:
  name: pi_a3c
  gamma: 0.999
  t_max: 10
  value_coeff: 0.5
  policy_coeff: 1.0
  entropy_coeff: 0.01
  imitation_coeff: 1.0
  critic_loss: l2
  a3c_loss_on_demo: true
  demo_share: 0.0
  imitation_target: action
  imitation_temperature: 1.0
  demo_replay: 0
  demo_replay_batch: 64
  demo_replay_coeff: 1.0
  demo_replay_anneal_frames: 0
  safety_coeff: 0.0
  safety_net_coeff: 0.0
  safety_net_unsafe_weight: 5.0
  filter_leak: 0.0
  filter_leak_start: 0
  filter_leak_frames: 0
  lr: 0.0001
  adam_eps: 1.0e-05
  weight_decay: 1.0e-05
  max_grad_norm: 40.0
  lock_updates: false
  collect: loop
model:
  name: paper
  channels: 32
  conv_layers: 4
  kernel_size: 3
  hidden: 128
  activation: relu
  masked_actions: false
  action_filter: none
  safety_net: false
  safety_threshold: 0.5
  danger_planes: 10
  compute_dtype: auto
logger:
  backend: csv
k: 0
rollouts: 75
seed: 1
workers: 2
total_frames: 0
time_limit_s: 2400
resume: null
init: runs/search_distill_simple_s1
stats_window: 100
log_every_s: 10
checkpoint_every_s: 120
progress: auto
eval_games: 200
eval_every_s: 1200
eval_seed: 0
eval_modes:
- sample
- greedy
eval_action_filter: null
start_method: forkserver
allow_oversubscribe: false
