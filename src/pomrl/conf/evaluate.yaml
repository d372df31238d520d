# python -m pomrl.evaluate: play `games` games of `agent` against `opp`, seats alternated, paper mode by default.
#   python -m pomrl.evaluate agent=mcts opp=simple games=200 rollouts=150
#   make evaluate ARGS="agent=mcts opp=static games=200"
defaults:
  - env: mini_pommerman     # start_mode / tie_mode: random_corners + paper by default (the paper's mode)
  - opp: static             # the opponent: static | random | simple | safe_random (pomrl/conf/opp/)
  - demo: mcts              # the UCT parameters of agent=mcts (rollouts, depth, c)
  - _self_

agent: mcts                 # mcts | simple | static | random | safe_random | checkpoint (a trained policy: ckpt=)
games: 200                  # number of games; game g: the agent plays seat g % 2
seed: 0                     # boards and every agent's random stream derive from it (game g owns its streams)
rollouts: 75                # UCT rollouts per move for agent=mcts (demo.rollouts follows it); paper: 75, 150
rollout_opponent_model: null  # agent=mcts: the opponent model in the rollouts only (null: as demo.opponent_model);
                            # demo.opponent_model (the demo group) is how the search moves the opponent: random
                            # (paper) | static | simple | safe_random; the real opponent: demo.opponent_model='${opp.name}'
ckpt: null                  # agent=checkpoint: a checkpoint / models/<name>.pt file, or a run dir (its final.pt, else last.pt)
policy_mode: greedy         # agent=checkpoint: greedy (most likely action) | sample (softmax draw from the game's stream)
action_filter: null         # agent=checkpoint: null = the network's own model.action_filter | none | safe (override,
                            # e.g. action_filter=none plays a policy trained with the safe-action filter without it)
head: policy                # agent=checkpoint: policy | student (the model.student_head of a run trained with it: acts without any filter)
temperature: 1.0            # agent=checkpoint, policy_mode=sample: draw from softmax(logits / temperature); 1 = the trained policy
log_every: 10               # progress line on stderr every this many games (0: none)

hydra:
  run:
    dir: outputs/evaluate/${agent}_vs_${opp.name}/${now:%Y-%m-%d_%H-%M-%S-%f}
  job:
    chdir: false
