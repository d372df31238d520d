# @package _global_
# PI-A3C with one MCTS demonstrator worker at 150 rollouts per move
algo:
  name: pi_a3c            # planner imitation on workers 0..k-1
k: 1                      # demonstrator workers
rollouts: 150             # MCTS rollouts per demonstrator move
