# @package _global_
# PI-A3C with 6 MCTS demonstrator worker(s) at 150 rollouts per move (paper Figure 3c)
algo:
  name: pi_a3c            # planner imitation on workers 0..k-1
k: 6                     # demonstrator workers
rollouts: 150             # MCTS rollouts per demonstrator move
