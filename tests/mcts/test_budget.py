"""Per-game search budgets and the adaptive controller (demo.budget: adaptive)."""

from __future__ import annotations

import numpy as np
import pytest

from pomrl.mcts import UCTSearch
from pomrl.mcts.budget import AdaptiveBudget
from pomrl.sim.constants import STATE_SIZE
from pomrl.sim.core import new_state, step
from pomrl.sim.generate import reset
from pomrl.sim.rng import make_rng


def _states(n: int, seed: int = 0) -> np.ndarray:
    out = np.zeros((n, STATE_SIZE), dtype=np.int16)
    for b in range(n):
        s = new_state()
        reset(s, make_rng(seed + b), 1)
        for _ in range(4):
            step(s, 0, 0)
        out[b] = s
    return out


def test_the_mean_rollouts_per_move_match_the_fixed_budget():
    """20,000 moves in batches of 32 whose danger share jumps from 20% to 80% midway: the running mean stays
    within 1% of the target, and in every call dangerous moves get ``ratio`` times the rollouts of quiet ones."""
    ctl = AdaptiveBudget(75, ratio=4.0)
    g = np.random.default_rng(0)
    for call in range(625):
        d = g.random(32) < (0.2 if call < 312 else 0.8)
        d[:2] = [True, False]
        b = ctl.budgets(d)
        assert b.dtype == np.int64 and b.shape == (32,) and b.min() >= 1 and b.max() <= ctl.cap
        assert len(set(b[d])) == len(set(b[~d])) == 1  # one hi, one lo per call
        assert abs(b[d][0] / b[~d][0] - 4.0) < 0.2
        if call in (311, 624):  # the end of each phase
            assert abs(ctl.mean - 75) < 0.75, (call, ctl.mean)
            assert b[d][0] > 75 > b[~d][0]
    assert ctl.moves == 20_000 and abs(ctl.spent / ctl.moves - 75) < 0.75


def test_ratio_one_is_the_fixed_budget_and_bad_values_raise():
    ctl = AdaptiveBudget(75, ratio=1.0)
    for d in ([True, False, True], [False] * 5, [True]):
        assert ctl.budgets(np.array(d)).tolist() == [75] * len(d)
    with pytest.raises(ValueError, match="adaptive_ratio"):
        AdaptiveBudget(75, ratio=0.5)
    with pytest.raises(ValueError, match="rollouts"):
        AdaptiveBudget(0)


@pytest.mark.parametrize("biased", [False, True])
def test_per_game_budgets(biased):
    """Each game's root visits sum to its own budget; a budget equal to ``rollouts`` is the fixed search."""
    states = _states(4)
    seats = np.array([0, 1, 0, 1])
    policy = (lambda st, se: np.full((st.shape[0], 6), 1 / 6)) if biased else None
    fixed = UCTSearch(40, seed=5, rollout_policy=policy).search(states, seats)
    same = UCTSearch(40, seed=5, rollout_policy=policy).search(states, seats, budgets=np.full(4, 40))
    assert all(np.array_equal(x, y) for x, y in zip(fixed, same))
    search = UCTSearch(40, seed=5, rollout_policy=policy, max_rollouts=120)
    budgets = np.array([7, 120, 40, 1])
    _, visits, _ = search.search(states, seats, budgets=budgets)
    assert visits.sum(1).tolist() == budgets.tolist()
    ws = search.workspace
    search.search(states, seats, budgets=np.array([120, 3, 9, 60]))
    assert search.workspace is ws  # sized once by max_rollouts: no allocation per move
    with pytest.raises(ValueError, match="budgets"):
        search.search(states, seats, budgets=np.array([5, 0, 5, 5]))
