# UCT demonstrator (paper: vanilla UCT, UCB1 C=sqrt(2), robust child)
name: mcts              # demonstrator kind
rollouts: ${rollouts}   # rollouts (simulations) per move; paper: 75 or 150
depth: 25               # maximum search depth from the root state; paper: 25
c: 1.4142135623730951   # UCB1 exploration constant; paper: sqrt(2)
rollout_policy: random  # the searcher's rollout moves: random (paper PI-A3C) | network (paper PI-A3C-NN: biased by the policy head) | safe_random (safe rollouts: safe_random's draw)
opponent_model: random  # how the opponent moves inside the search: random (paper: all agents random) | static | simple | safe_random | learned (a small network trained online on the opponent's moves)
# research options (issue 12, docs/mcts.md "Research options"); the first choice is the paper's behaviour
trigger: always         # always (paper: the planner acts on every step) | danger (only where a bomb, flames or the opponent can reach the learner; the worker's policy elsewhere)
acting: planner         # planner (paper: the planner's move is played) | learner (the worker's policy plays every step, the planner's move is the imitation label: DAgger)
planner: uct            # uct (paper: the search) | safe_random (a control without search: a uniform draw among the safe filter's actions)
budget: fixed           # fixed (paper: `rollouts` per move) | adaptive (dangerous states get adaptive_ratio x the rollouts of quiet ones; mean per move = rollouts)
adaptive_ratio: 4.0     # budget=adaptive: rollouts of a dangerous move / rollouts of a quiet one (>= 1; 1 = fixed)
tie_break: first        # the robust child's ties (its mean value, visits within one of its count): first (the lowest action, Stop first, as every earlier search) | random (a uniform draw among them)
action_filter: none     # none (paper) | safe (the root of the search keeps only the actions safe_random's check does not prove fatal)
opp_model_lr: 0.01      # opponent_model=learned: Adam learning rate of the opponent network (trained on the opponent's real moves)
opp_model_steps: 4      # opponent_model=learned: Adam steps per training window
