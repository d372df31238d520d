# python -m pomrl.distill teacher=RUN_DIR: teach a network to act WITHOUT the safe-action filter, from a teacher
# trained WITH it (model.action_filter=safe), by DAgger distillation (docs/training.md, "Distillation");
# or teacher=mcts opp=simple: distil the UCT player of demo: (a search teacher) into a network.
#   make distill TEACHER=runs/<run dir>          (then: python -m pomrl.evaluate agent=checkpoint ckpt=<its run dir>)
defaults:
  - opp: null              # the opponent of the collected and the evaluation games (pomrl/conf/opp/): null = the teacher's own
  - env: mini_pommerman   # start_mode / tie_mode of the collected games and of the evaluation (paper mode by default)
  - _self_
  - override hydra/job_logging: none   # Hydra writes no log: the run writes its own distill.log
  - override hydra/hydra_logging: none

teacher: null             # the teacher: a run directory or checkpoint (train or shipped model), or mcts (the UCT player of demo:); required
init: null                # the student's first weights: null = the teacher's (a network teacher) or fresh (teacher=mcts); or a run dir / checkpoint
seed: 0                   # the student's initialisation of new weights, the minibatches and every game stream
rounds: 10                # DAgger rounds: collect states, then train on everything collected so far
states_per_round: 100000  # states kept per round (round 0: the teacher plays; later rounds: the student)
student_share: 1.0        # rounds >= 1: the share of games the student plays (the rest: the teacher); 1 = DAgger
keep_quiet: 0.25          # share of the quiet states (every action safe) that are kept; states with an unsafe action always are
steps_per_round: 1500     # optimiser steps per round, on minibatches drawn uniformly from everything collected
batch_size: 512           # states per optimiser step
lr: 1.0e-3                # Adam learning rate of the student
margin: 10.0              # hinge target: every unsafe logit below logsumexp(safe logits) - margin (0 = imitation only)
num_envs: 256             # games played at once while collecting
time_limit_s: 1200        # stop after this wall time in seconds (20 min, as measured; the current round ends early), 0 = no limit
model:
  danger_planes: 10       # the student's extra input planes (pomrl.features.danger); 0 = the teacher's 28 planes
env:
  danger_planes: ${model.danger_planes}  # the student's observations carry them (as the training env's, env.danger_planes)
demo:                     # teacher=mcts only: the UCT teacher (pomrl.mcts.uct.UCTSearch; docs/mcts.md)
  rollouts: 75            # iterations per move; paper: 75 or 150
  depth: 25               # maximum search depth from the root; paper: 25
  c: 1.4142135623730951   # UCB1 exploration constant; paper: sqrt(2)
  opponent_model: simple  # the opponent in the tree and rollouts: random (paper) | static | simple | safe_random
  action_filter: safe     # none (paper) | safe: the root keeps only the actions safe_random's check does not prove fatal
  target: action          # action (the searched move, one-hot; the paper's chosen-action target) | visits (root visit distribution)
  threads: 2              # searchers in parallel threads (one per core); the labels do not depend on it
eval_games: 200           # games of the final evaluation (eval.json), vs the opponent, in the env mode; 0 = none
eval_seed: 0              # seed of the evaluation games (the collected games never use its streams)
eval_modes: [sample, greedy]  # policies evaluated; the first gives the eval: line
round_eval_games: 100     # after each round: games of the first eval mode on seed eval_seed + 1 (metrics.csv's learning curve); 0 = none

hydra:
  run:
    dir: runs/${now:%Y-%m-%d_%H-%M-%S}_distill_s${seed}
  output_subdir: null     # no .hydra/ dir: the run writes config.yaml itself after validation
  job:
    chdir: false
