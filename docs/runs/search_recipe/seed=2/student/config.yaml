# pomrl.distill config (resolved); command: python -m pomrl.distill teacher=mcts opp=simple seed=2 rounds=30 states_per_round=50000 steps_per_round=1000 time_limit_s=3600
opp: simple
env:
  num_envs: 16
  start_mode: random_corners
  tie_mode: paper
  learner_seat: random
  danger_planes: 10
  max_steps: 800
teacher: mcts
init: null
seed: 2
rounds: 30
states_per_round: 50000
student_share: 1.0
keep_quiet: 0.25
steps_per_round: 1000
batch_size: 512
lr: 0.001
margin: 10.0
num_envs: 256
time_limit_s: 3600
model:
  danger_planes: 10
demo:
  rollouts: 75
  depth: 25
  c: 1.4142135623730951
  opponent_model: simple
  action_filter: safe
  target: action
  threads: 2
eval_games: 200
eval_seed: 0
eval_modes:
- sample
- greedy
round_eval_games: 100
