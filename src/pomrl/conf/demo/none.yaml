# no demonstrator: plain A3C (k must be 0)
name: none              # demonstrator kind
rollouts: ${rollouts}   # unused without a demonstrator; kept so overrides of `rollouts` always resolve
depth: 25               # unused without a demonstrator
c: 1.4142135623730951   # unused without a demonstrator
rollout_policy: random  # unused without a demonstrator
opponent_model: random  # unused without a demonstrator
trigger: always         # unused without a demonstrator
acting: planner         # unused without a demonstrator
planner: uct            # unused without a demonstrator
budget: fixed           # unused without a demonstrator
adaptive_ratio: 4.0     # unused without a demonstrator
tie_break: first        # unused without a demonstrator
action_filter: none     # unused without a demonstrator
opp_model_lr: 0.01      # unused without a demonstrator
opp_model_steps: 4      # unused without a demonstrator
