# python -m pomrl.play: watch games of `agent` against `opp` in the terminal, save them as a GIF and/or a replay.
#   python -m pomrl.play agent=mcts opp=simple gif=game.gif
#   python -m pomrl.play agent=checkpoint ckpt=runs/.../last.pt replay=game.jsonl.gz   (make play CKPT=... GIF=...)
#   python -m pomrl.play replay_in=game.jsonl.gz gif=again.gif                        (watch a saved game)
defaults:
  - env: mini_pommerman     # start_mode / tie_mode: random_corners + paper by default (the paper's mode)
  - opp: simple             # the opponent: static | random | simple | safe_random (pomrl/conf/opp/)
  - demo: mcts              # the UCT parameters of agent=mcts (rollouts, depth, c)
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

agent: simple               # mcts | simple | static | random | safe_random | checkpoint (needs ckpt=PATH)
ckpt: null                  # checkpoint file (or run dir: its last.pt) for agent=checkpoint
policy_mode: greedy         # agent=checkpoint: greedy (most likely action) | sample (from the game's stream)
head: policy                # agent=checkpoint: policy | student (the model.student_head of a run trained with it, no filter)
temperature: 1.0            # agent=checkpoint, policy_mode=sample: draw from softmax(logits / temperature); 1 = the trained policy
seed: 0                     # boards and every agent's random stream derive from it (as in pomrl.evaluate)
games: 1                    # number of games; game g puts the agent in seat `seat` (alternate: g % 2)
seat: alternate             # alternate (game g: seat g % 2, so game 0 is agent 0 = blue) | 0 | 1
rollouts: 75                # UCT rollouts per move for agent=mcts (demo.rollouts follows it); paper: 75, 150
k: null                     # unused by play (accepted so that `make play k=...` composes)
max_steps: 800              # stop a game after this many steps (800: the rules' limit; fewer: result Incomplete)
ascii: true                 # redraw the board in the terminal after every step (false: only the result lines)
fps: 4                      # terminal redraws per second (0: no delay)
gif: null                   # PATH: write an animated GIF of the game (games > 1: PATH_<g>.gif for game g)
gif_fps: 6                  # frames per second of the GIF
cell: 32                    # GIF pixels per board cell
replay: null                # PATH (.jsonl or .jsonl.gz): save the games as a replay (reference trace format)
replay_in: null             # PATH: watch the games of a saved replay instead of playing (agent/opp unused)

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
