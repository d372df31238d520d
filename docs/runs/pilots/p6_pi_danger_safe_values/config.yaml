# pomrl.train config (resolved); command: /work/exp/src/pomrl/train.py progress=false total_frames=0 opp=static k=1 seed=0 time_limit_s=480 algo.gamma=0.99 algo.lr=5e-4 demo.opponent_model=static demo.trigger=danger algo.imitation_target=values algo.imitation_temperature=0.1 hydra.run.dir=runs/p6_pi_danger_safe_values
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
  opponent_model: static
  trigger: danger
algo:
  name: pi_a3c
  gamma: 0.99
  t_max: 10
  value_coeff: 0.5
  policy_coeff: 1.0
  entropy_coeff: 0.01
  imitation_coeff: 1.0
  critic_loss: l2
  a3c_loss_on_demo: true
  imitation_target: values
  imitation_temperature: 0.1
  demo_replay: 0
  demo_replay_batch: 64
  demo_replay_coeff: 1.0
  demo_replay_anneal_frames: 0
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
k: 1
rollouts: 75
seed: 0
workers: 2
total_frames: 0
time_limit_s: 480
resume: null
stats_window: 100
log_every_s: 10
checkpoint_every_s: 120
progress: false
start_method: spawn
