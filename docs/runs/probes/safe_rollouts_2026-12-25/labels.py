"""The labels of UCT with uniform and with safe rollouts, first and random tie-break (docs/mcts.md "Safe rollouts").

python docs/runs/probes/safe_rollouts_2026-12-25/labels.py   (output: labels.txt beside it)
"""

import numpy as np

from pomrl.mcts import UCTSearch
from pomrl.mcts.benchmark import _ms_per_move, midgame_states

states = midgame_states(48)
seats = np.arange(len(states)) % 2
print("48 mid-game positions, 75 rollouts, root filter safe, static opponent model, seed 3")
print("rollouts     tie     flat values  move counts (Stop up down left right Bomb)  mean root value")
for rollout_self, tie in [("random", "first"), ("random", "random"), ("safe_random", "first"), ("safe_random", "random")]:
    out = UCTSearch(
        75, seed=3, opponent="static", rollout_self=rollout_self, action_filter="safe", tie_break=tie
    ).search(states, seats)
    visited = out.visits > 0
    flat = np.array([np.ptp(out.values[b][visited[b]]) == 0 for b in range(len(states))])
    value = (out.visits * out.values).sum(1) / out.visits.sum(1)
    hist = np.bincount(out.action, minlength=6).tolist()
    print(f"{rollout_self:12s} {tie:7s} {flat.mean():.2f}         {hist}  {value.mean():+.3f}")
sub = midgame_states(12)
for r in range(3):
    a, b = _ms_per_move(sub, 75, 3), _ms_per_move(sub, 75, 3, rollout_self="safe_random")
    print(f"ms per 75-rollout move (12 positions), pair {r}: uniform {a:.3f}, safe {b:.3f}, ratio {b / a:.2f}")
