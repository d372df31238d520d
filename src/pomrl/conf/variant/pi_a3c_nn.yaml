# @package _global_
# PI-A3C-NN: the demonstrator's rollouts are biased by the network's policy head (paper Figure 4)
algo:
  name: pi_a3c            # planner imitation on workers 0..k-1
k: 1                      # demonstrator workers
rollouts: 75              # MCTS rollouts per demonstrator move
demo:
  rollout_policy: network # rollouts follow the policy head instead of uniform random actions
