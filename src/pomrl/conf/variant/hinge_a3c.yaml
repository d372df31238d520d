# @package _global_
# plain A3C with the hinge family's setting (pomrl/conf/variant/hinge.yaml): no filter when acting, the hinge
defaults:
  - hinge
  - _self_
k: 0                      # demonstrator workers
rollouts: 75              # MCTS rollouts per demonstrator move (unused with k = 0)
demo:
  action_filter: none     # no demonstrator, so no root filter (unused with k = 0)
