# pomrl.distill config (resolved); command: python -m pomrl.distill teacher=runs/unfiltered_static_s2/teacher seed=2 rounds=16 time_limit_s=2700
env:
  num_envs: 16
  start_mode: random_corners
  tie_mode: paper
  learner_seat: random
  max_steps: 800
teacher: runs/unfiltered_static_s2/teacher
opp: static
seed: 2
rounds: 16
states_per_round: 100000
student_share: 1.0
keep_quiet: 0.25
steps_per_round: 1500
batch_size: 512
lr: 0.001
margin: 10.0
num_envs: 256
time_limit_s: 2700
model:
  danger_planes: 10
eval_games: 200
eval_seed: 0
eval_modes:
- sample
- greedy
round_eval_games: 100
