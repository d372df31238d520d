# no demonstrator: plain A3C (k must be 0)
name: none              # demonstrator kind
rollouts: ${rollouts}   # unused without a demonstrator; kept so overrides of `rollouts` always resolve
depth: 25               # unused without a demonstrator
c: 1.4142135623730951   # unused without a demonstrator
rollout_policy: random  # unused without a demonstrator
opponent_model: random  # unused without a demonstrator
