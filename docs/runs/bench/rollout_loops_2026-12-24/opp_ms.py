import sys, time, json, numpy as np
from pomrl.mcts.benchmark import midgame_states, _ms_per_move
states = midgame_states(24)
out = {}
for opp in ("random", "static", "simple"):
    out[opp] = _ms_per_move(states, 75, 7, opponent=opp)
print(json.dumps(out))
