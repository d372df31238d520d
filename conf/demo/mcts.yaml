# UCT demonstrator (paper: vanilla UCT, UCB1 C=sqrt(2), robust child)
name: mcts              # demonstrator kind
rollouts: ${rollouts}   # rollouts (simulations) per move; paper: 75 or 150
depth: 25               # maximum search depth from the root state; paper: 25
c: 1.4142135623730951   # UCB1 exploration constant; paper: sqrt(2)
rollout_policy: random  # random (paper PI-A3C) | network (paper PI-A3C-NN: rollouts biased by the policy head)
opponent_model: random  # how the opponent moves inside the search: random (paper: all agents random) | static | simple | safe_random
