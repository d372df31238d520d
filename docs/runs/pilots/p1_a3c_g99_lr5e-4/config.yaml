# pomrl.train config (resolved); command: /work/exp/src/pomrl/train.py opp=static k=0 algo=a3c seed=0 total_frames=0 time_limit_s=300 progress=false algo.gamma=0.99 algo.lr=5e-4 hydra.run.dir=runs/p1_a3c_g99_lr5e-4
env:
  num_envs: 32
  start_mode: random_corners
  tie_mode: paper
  learner_seat: random
  max_steps: 800
opp:
  name: static
demo:
  name: mcts
  rollouts: 75
  depth: 25
  c: 1.4142135623730951
  rollout_policy: random
  opponent_model: random
algo:
  name: a3c
  gamma: 0.99
  t_max: 10
  value_coeff: 0.5
  policy_coeff: 1.0
  entropy_coeff: 0.01
  imitation_coeff: 1.0
  critic_loss: l2
  a3c_loss_on_demo: true
  lr: 0.0005
  adam_eps: 1.0e-05
  weight_decay: 1.0e-05
  max_grad_norm: 40.0
  lock_updates: false
  rollout: loop
model:
  name: paper
  channels: 32
  conv_layers: 4
  kernel_size: 3
  hidden: 128
  activation: relu
  masked_actions: false
  compute_dtype: auto
logger:
  backend: csv
k: 0
rollouts: 75
seed: 0
workers: 2
total_frames: 0
time_limit_s: 300
resume: null
stats_window: 100
log_every_s: 10
checkpoint_every_s: 120
progress: false
start_method: spawn
