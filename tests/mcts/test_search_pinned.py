"""Pinned results of the UCT search: the exact root visits, backed-up value sums and moves of fixed-seed searches.

The expected numbers were recorded once from the code before issue 14's refactor (the compiled kernels took some
20 arrays by position; every call now names them by keyword). Any change of a single random draw, of the order in
which the kernels consume the streams, or of a mixed-up argument changes them. Do not re-record them to make a refactor
pass: a refactor must leave them as they are; only a deliberate change of the algorithm may re-record them (and
says so in its commit).

Cases: the paper's random opponent at 75 and 150 rollouts, each built-in opponent model, a separate rollout model,
the learned model (fixed weights), the safe root filter, the reference tie mode, other depth / C, network-biased
rollouts (the split descend / finish path), per-game budgets, caller streams and two calls in a row (the streams
advance); safe rollouts (``rollout_self="safe_random"``, recorded when they were added). Positions: three boards
from the simulator's ``reset`` advanced by 0, 9 and 23 fixed random steps.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from pomrl.envs.games import reset_games_nb, step_games_nb
from pomrl.mcts import SearchOutput, UCTSearch, uct_search
from pomrl.mcts.opponent_model import DEFAULT_HIDDEN, num_weights
from pomrl.mcts.uct import descend_batch, finish_batch, reset_batch_trees, root_stats_batch, search_batch
from pomrl.sim.constants import NUM_ACTIONS, START_RANDOM_CORNERS, STATE_SIZE
from pomrl.sim.core import copy_state, is_done, new_state, step
from pomrl.sim.generate import reset
from pomrl.sim.rng import make_rng, make_rngs

_ADVANCE = (0, 9, 23)


def positions() -> tuple[np.ndarray, np.ndarray]:
    """Three positions [3, S] (fixed boards, fixed random steps that keep the game running) and seats 0, 1, 0."""
    out = []
    for k, n in enumerate(_ADVANCE):
        s = new_state()
        reset(s, make_rng(100 + k), START_RANDOM_CORNERS)
        prev = new_state()
        draws = np.random.default_rng(k)
        taken = 0
        while taken < n:
            a0, a1 = (int(x) for x in draws.integers(0, NUM_ACTIONS, 2))
            copy_state(prev, s)
            step(s, a0, a1)
            if is_done(s):
                copy_state(s, prev)  # a step that ends the game is undone; the next draws go on
                continue
            taken += 1
        out.append(s.copy())
    return np.stack(out).astype(np.int16).reshape(len(_ADVANCE), STATE_SIZE), np.array([0, 1, 0], dtype=np.int64)


def _weights() -> np.ndarray:
    return np.random.default_rng(0).normal(0.0, 0.3, num_weights(DEFAULT_HIDDEN)).astype(np.float32)


def _policy(states: np.ndarray, seats: np.ndarray) -> np.ndarray:
    """A deterministic rollout policy: integer weights 1..4 from the state's contents."""
    h = states.astype(np.int64).sum(axis=1) + 7 * seats
    return (1 + (h[:, None] + np.arange(NUM_ACTIONS)[None] * 3) % 4).astype(np.float64)


CASES = {
    "random_75": {"rollouts": 75},
    "random_150": {"rollouts": 150},
    "static_75": {"rollouts": 75, "opponent": "static"},
    "simple_75": {"rollouts": 75, "opponent": "simple"},
    "safe_random_75": {"rollouts": 75, "opponent": "safe_random"},
    "simple_tree_random_rollouts_75": {"rollouts": 75, "opponent": "simple", "rollout_opponent": "random"},
    "learned_75": {"rollouts": 75, "opponent": "learned", "weights": True},
    "learned_tree_static_rollouts_150": {
        "rollouts": 150,
        "opponent": "learned",
        "rollout_opponent": "static",
        "weights": True,
    },
    "safe_filter_75": {"rollouts": 75, "action_filter": "safe"},
    "safe_filter_simple_150": {"rollouts": 150, "action_filter": "safe", "opponent": "simple"},
    "reference_ties_75": {"rollouts": 75, "tie_mode": "reference"},
    "depth_8_c_half_150": {"rollouts": 150, "depth": 8, "c": 0.5},
    "biased_75": {"rollouts": 75, "policy": True},
    "biased_safe_learned_150": {
        "rollouts": 150,
        "policy": True,
        "action_filter": "safe",
        "opponent": "learned",
        "weights": True,
    },
    "budgets": {"rollouts": 75, "budgets": [30, 150, 9], "max_rollouts": 150},
    "biased_budgets": {"rollouts": 75, "budgets": [150, 7, 75], "max_rollouts": 150, "policy": True},
    "caller_streams_75": {"rollouts": 75, "rngs": 3},
    "second_call_75": {"rollouts": 75, "calls": 2},
    "safe_rollouts_75": {"rollouts": 75, "rollout_self": "safe_random"},
    "safe_rollouts_static_150": {"rollouts": 150, "rollout_self": "safe_random", "opponent": "static"},
}


def run_case(name: str) -> dict:
    """The case's result: moves [3], root visits [3, 6] and value sums [3, 6] (integers) of its (last) call."""
    kw = dict(CASES[name])
    states, seats = positions()
    budgets = kw.pop("budgets", None)
    rngs = kw.pop("rngs", None)
    calls = kw.pop("calls", 1)
    if kw.pop("weights", False):
        kw["opponent_weights"] = _weights()
    if kw.pop("policy", False):
        kw["rollout_policy"] = _policy
    search = UCTSearch(seed=11, **kw)
    for _ in range(calls):
        res = search.search(
            states,
            seats,
            rngs=None if rngs is None else make_rngs(rngs, states.shape[0]),
            budgets=None if budgets is None else np.array(budgets, dtype=np.int64),
        )
    actions, visits, values = res  # works for a plain tuple as for the named result
    visits = visits.astype(np.int64)
    sums = np.rint(values.astype(np.float64) * visits).astype(np.int64)
    return {"action": actions.tolist(), "visits": visits.tolist(), "value_sum": sums.tolist()}


# recorded from the code before the refactor (see the module docstring)
EXPECTED: dict[str, dict] = {
    "biased_75": {
        "action": [0, 1, 3],
        "visits": [[31, 17, 3, 10, 6, 8], [5, 32, 8, 10, 8, 12], [7, 7, 7, 40, 7, 7]],
        "value_sum": [[15, 1, -3, -2, -3, -2], [-5, -3, -6, -6, -6, -6], [-7, -7, -7, -11, -7, -7]],
    },
    "biased_budgets": {
        "action": [0, 5, 3],
        "visits": [[63, 19, 9, 39, 11, 9], [1, 1, 1, 1, 1, 2], [7, 7, 7, 40, 7, 7]],
        "value_sum": [[21, 0, -4, 8, -2, -3], [-1, -1, -1, -1, -1, 0], [-7, -7, -7, -11, -7, -7]],
    },
    "biased_safe_learned_150": {
        "action": [1, 1, 3],
        "visits": [[45, 53, 8, 12, 22, 10], [3, 128, 5, 5, 3, 6], [0, 0, 0, 150, 0, 0]],
        "value_sum": [[-1, 0, -6, -6, -4, -6], [-3, 102, -3, -3, -3, -2], [0, 0, 0, 17, 0, 0]],
    },
    "budgets": {
        "action": [1, 1, 0],
        "visits": [[6, 8, 6, 3, 5, 2], [4, 127, 4, 4, 4, 7], [2, 2, 2, 1, 1, 1]],
        "value_sum": [[0, 2, 0, -2, -1, -2], [-4, 64, -4, -4, -4, -3], [-2, -2, -2, -1, -1, -1]],
    },
    "caller_streams_75": {
        "action": [4, 1, 3],
        "visits": [[5, 13, 13, 18, 24, 2], [4, 47, 6, 6, 6, 6], [5, 5, 5, 50, 5, 5]],
        "value_sum": [[-2, 3, 3, 7, 10, -2], [-4, 16, -4, -4, -4, -4], [-5, -5, -5, 1, -5, -5]],
    },
    "depth_8_c_half_150": {
        "action": [0, 1, 3],
        "visits": [[25, 25, 25, 25, 25, 25], [2, 129, 2, 2, 7, 8], [4, 4, 4, 132, 3, 3]],
        "value_sum": [[0, 0, 0, 0, 0, 0], [-2, 89, -2, -2, -5, -5], [-4, -4, -4, 55, -3, -3]],
    },
    "learned_75": {
        "action": [2, 1, 3],
        "visits": [[21, 8, 24, 11, 8, 3], [4, 56, 4, 4, 3, 4], [11, 11, 11, 20, 11, 11]],
        "value_sum": [[0, -3, 1, -3, 1, -3], [-2, 38, -2, -2, -3, -2], [-11, -11, -11, -10, -11, -11]],
    },
    "learned_tree_static_rollouts_150": {
        "action": [0, 1, 3],
        "visits": [[44, 37, 42, 9, 9, 9], [3, 135, 3, 3, 3, 3], [9, 9, 9, 106, 9, 8]],
        "value_sum": [[5, 0, 1, -5, -5, -5], [-3, 105, -3, -3, -3, -3], [-9, -9, -9, -21, -9, -8]],
    },
    "random_150": {
        "action": [1, 1, 3],
        "visits": [[29, 53, 18, 6, 37, 7], [4, 127, 4, 4, 4, 7], [5, 5, 5, 125, 5, 5]],
        "value_sum": [[-1, 9, -4, -5, 1, -5], [-4, 64, -4, -4, -4, -3], [-5, -5, -5, 26, -5, -5]],
    },
    "random_75": {
        "action": [1, 1, 3],
        "visits": [[14, 29, 13, 4, 12, 3], [3, 56, 3, 3, 3, 7], [5, 5, 5, 50, 5, 5]],
        "value_sum": [[-1, 5, -1, -3, -2, -3], [-3, 20, -3, -3, -3, -3], [-5, -5, -5, 6, -5, -5]],
    },
    "reference_ties_75": {
        "action": [2, 1, 3],
        "visits": [[10, 10, 32, 12, 8, 3], [3, 56, 3, 3, 3, 7], [5, 5, 5, 50, 5, 5]],
        "value_sum": [[0, 0, 17, 1, -1, -3], [-3, 20, -3, -3, -3, -3], [-5, -5, -5, 7, -5, -5]],
    },
    "safe_filter_75": {
        "action": [1, 1, 3],
        "visits": [[14, 29, 13, 4, 12, 3], [3, 56, 3, 3, 3, 7], [0, 0, 0, 75, 0, 0]],
        "value_sum": [[-1, 5, -1, -3, -2, -3], [-3, 20, -3, -3, -3, -3], [0, 0, 0, 13, 0, 0]],
    },
    "safe_filter_simple_150": {
        "action": [3, 1, 3],
        "visits": [[15, 20, 21, 55, 26, 13], [22, 28, 25, 25, 22, 28], [0, 0, 0, 150, 0, 0]],
        "value_sum": [[-12, -14, -14, -22, -16, -11], [-22, -26, -24, -24, -22, -26], [0, 0, 0, -88, 0, 0]],
    },
    "safe_random_75": {
        "action": [3, 1, 3],
        "visits": [[8, 10, 14, 20, 12, 11], [10, 23, 10, 10, 11, 11], [11, 11, 11, 20, 11, 11]],
        "value_sum": [[-7, -8, -8, -10, -8, -8], [-10, -15, -10, -10, -10, -10], [-11, -11, -11, -14, -11, -11]],
    },
    # recorded when safe rollouts were added (2026-12-25), from the code that added them
    "safe_rollouts_75": {
        "action": [3, 1, 3],
        "visits": [[16, 7, 12, 18, 10, 12], [5, 48, 4, 6, 6, 6], [4, 4, 4, 55, 4, 4]],
        "value_sum": [[13, 3, 8, 15, 6, 8], [-3, 25, -3, -2, -2, -2], [-4, -4, -4, 20, -4, -4]],
    },
    "safe_rollouts_static_150": {
        "action": [0, 1, 3],
        "visits": [[25, 25, 25, 25, 25, 25], [6, 124, 4, 4, 6, 6], [8, 8, 8, 110, 8, 8]],
        "value_sum": [[0, 0, 0, 0, 0, 0], [-2, 100, -2, -2, -2, -2], [-8, -8, -8, -16, -8, -8]],
    },
    "second_call_75": {
        "action": [0, 1, 3],
        "visits": [[25, 5, 16, 5, 19, 5], [3, 58, 5, 3, 3, 3], [5, 5, 5, 52, 4, 4]],
        "value_sum": [[9, -3, 2, -2, 4, -3], [-3, 28, -3, -3, -3, -3], [-5, -5, -5, 8, -4, -4]],
    },
    "simple_75": {
        "action": [3, 5, 0],
        "visits": [[6, 10, 12, 29, 9, 9], [11, 14, 14, 11, 11, 14], [13, 13, 13, 12, 12, 12]],
        "value_sum": [[-6, -7, -8, -10, -7, -7], [-11, -13, -13, -11, -11, -12], [-13, -13, -13, -12, -12, -12]],
    },
    "simple_tree_random_rollouts_75": {
        "action": [2, 1, 3],
        "visits": [[21, 4, 31, 12, 4, 3], [7, 39, 7, 7, 8, 7], [6, 6, 6, 45, 6, 6]],
        "value_sum": [[10, -2, 14, 2, -2, -3], [-7, -10, -7, -7, -7, -7], [-6, -6, -6, 2, -6, -6]],
    },
    "static_75": {
        "action": [0, 1, 3],
        "visits": [[18, 15, 11, 13, 9, 9], [5, 58, 3, 3, 3, 3], [11, 11, 11, 20, 11, 11]],
        "value_sum": [[-11, -10, -9, -10, -8, -8], [-3, 36, -3, -3, -3, -3], [-11, -11, -11, -14, -11, -11]],
    },
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_search_is_pinned(name):
    assert run_case(name) == EXPECTED[name]


def test_pinned_positions_are_mid_game():
    states, _ = positions()
    assert not any(is_done(s) for s in states)
    assert len({s.tobytes() for s in states}) == states.shape[0]


def test_search_returns_a_named_output():
    """``search`` and ``uct_search`` return a :class:`SearchOutput` (named fields; it still unpacks)."""
    states, seats = positions()
    out = UCTSearch(20, seed=3).search(states, seats)
    assert isinstance(out, SearchOutput) and SearchOutput._fields == ("action", "visits", "values")
    action, visits, values = out
    assert action is out.action and visits is out.visits and values is out.values
    assert out.action.dtype == np.int64 and out.action.shape == (3,)
    assert out.visits.dtype == np.float32 and out.visits.shape == (3, NUM_ACTIONS)
    assert out.values.dtype == np.float32 and out.values.shape == (3, NUM_ACTIONS)
    assert out.visits.sum(axis=1).tolist() == [20, 20, 20]
    one = uct_search(states[1], 1, rollouts=20, seed=3)
    assert isinstance(one, SearchOutput) and isinstance(one.action, int)
    assert one.visits.shape == (NUM_ACTIONS,) and one.values.shape == (NUM_ACTIONS,)


@pytest.mark.parametrize(
    "kernel",
    [search_batch, descend_batch, finish_batch, root_stats_batch, reset_batch_trees, reset_games_nb, step_games_nb],
)
def test_kernels_reject_a_misnamed_keyword(kernel):
    """The callers name every argument of the big kernels; a wrong name is a TypeError before any compilation."""
    names = list(inspect.signature(kernel.py_func).parameters)
    kwargs = dict.fromkeys(names[1:])
    kwargs[names[0] + "_typo"] = None
    with pytest.raises(TypeError):
        kernel(**kwargs)
