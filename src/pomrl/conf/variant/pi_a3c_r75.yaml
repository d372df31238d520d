# @package _global_
# PI-A3C with one MCTS demonstrator worker at 75 rollouts per move
algo:
  name: pi_a3c            # planner imitation on workers 0..k-1
k: 1                      # demonstrator workers
rollouts: 75              # MCTS rollouts per demonstrator move
