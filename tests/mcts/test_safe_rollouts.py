"""Safe rollouts (``UCTSearch(rollout_self="safe_random")``, ``demo.rollout_policy: safe_random``): the searcher's
own rollout moves are drawn as safe_random draws them, so a rollout after its own bomb does not walk into the
blast. The default (``random``) leaves every pinned search as it was (tests/mcts/test_search_pinned.py)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from pomrl.mcts import UCTDemonstrator, UCTSearch
from pomrl.sim.constants import START_RANDOM_CORNERS, STATE_SIZE
from pomrl.sim.core import new_state, step
from pomrl.sim.generate import reset
from pomrl.sim.rng import make_rng

BOMB, STOP = 5, 0


def just_bombed(n: int = 4) -> np.ndarray:
    """``n`` boards [n, S] one step after reset, agent 0 standing on the bomb it has just laid, agent 1 stopped."""
    out = []
    for k in range(n):
        s = new_state()
        reset(s, make_rng(300 + k), START_RANDOM_CORNERS)
        step(s, BOMB, STOP)
        out.append(s.copy())
    return np.stack(out).astype(np.int16).reshape(n, STATE_SIZE)


def mean_value(out) -> np.ndarray:
    """Each game's mean backed-up value over all root visits."""
    visits = out.visits.astype(np.float64)
    return (visits * out.values).sum(axis=1) / visits.sum(axis=1)


def test_safe_rollouts_back_up_fewer_of_the_searchers_own_deaths():
    """Against the static model (it never bombs, never moves) a rollout's -1 can only be the searcher's own
    death: standing on its fresh bomb, uniform rollouts die in its blast often, safe_random's almost never."""
    states = just_bombed()
    seats = np.zeros(states.shape[0], dtype=np.int64)
    plain = UCTSearch(150, seed=5, opponent="static").search(states, seats)
    safe = UCTSearch(150, seed=5, opponent="static", rollout_self="safe_random").search(states, seats)
    v_plain, v_safe = mean_value(plain), mean_value(safe)
    assert np.all(v_safe > v_plain), (v_plain, v_safe)
    assert v_plain.mean() < -0.2 and v_safe.mean() > -0.1, (v_plain, v_safe)


def test_safe_rollouts_change_the_draws_and_are_reproducible():
    states = just_bombed(2)
    seats = np.zeros(2, dtype=np.int64)
    a = UCTSearch(75, seed=1, rollout_self="safe_random").search(states, seats)
    b = UCTSearch(75, seed=1, rollout_self="safe_random").search(states, seats)
    c = UCTSearch(75, seed=1).search(states, seats)
    assert np.array_equal(a.visits, b.visits) and np.array_equal(a.values, b.values)
    assert not np.array_equal(a.values, c.values)
    assert a.visits.sum(axis=1).tolist() == [75, 75]


def test_unknown_rollout_self_is_refused():
    with pytest.raises(ValueError, match="rollout_self: expected one of"):
        UCTSearch(10, rollout_self="simple")


def test_demonstrator_passes_safe_rollouts_to_its_search():
    demo = UCTDemonstrator(rollouts=8, rollout_self="safe_random")
    assert demo.search.rollout_self == "safe_random"
    assert UCTDemonstrator(rollouts=8).search.rollout_self == "random"


def test_the_config_option_reaches_the_demonstrator_and_the_mcts_agent():
    """``demo.rollout_policy=safe_random`` validates, gives a demonstrator with safe rollouts, and serves
    ``pomrl.evaluate agent=mcts`` too."""
    import torch

    from pomrl.a3c.config import validate_train_config
    from pomrl.a3c.factories import make_demonstrator
    from pomrl.agents.registry import make_agent
    from pomrl.config import compose
    from pomrl.models import make_actor_critic

    cfg = compose("config", ["k=1", "rollouts=8", "demo.rollout_policy=safe_random"])
    validate_train_config(cfg)
    model = make_actor_critic(cfg["model"])
    with torch.no_grad():
        demo = make_demonstrator(cfg, 0, model)
    assert demo.search.rollout_self == "safe_random" and demo.search.tie_break == "first"
    tied = make_demonstrator({**cfg, "demo": {**cfg["demo"], "tie_break": "random"}}, 0, model)
    assert tied.search.tie_break == "random"
    ecfg = compose("evaluate", ["agent=mcts", "rollouts=8", "demo.rollout_policy=safe_random"], resolve=False)
    assert make_agent("mcts", ecfg).search.rollout_self == "safe_random"
    bad = compose("config", ["k=1", "demo.rollout_policy=simple"])
    with pytest.raises(
        ValueError, match=re.escape("demo.rollout_policy must be one of random | safe_random | network")
    ):
        validate_train_config(bad)


def test_random_tie_break_draws_among_the_tied_robust_children():
    """Safe rollouts against the static model from a fresh bomb back up 0 everywhere: every root action has the
    same value, and UCB's round-robin leaves visits within one of each other (75 = 3 x 13 + 3 x 12).
    ``tie_break="first"`` then plays Stop (action 0) in every game; ``random`` draws among all six, reproducibly
    for a seed, and leaves visits and values as they were."""
    states = np.repeat(just_bombed(1), 40, axis=0)
    seats = np.zeros(40, dtype=np.int64)
    first = UCTSearch(75, seed=2, opponent="static", rollout_self="safe_random").search(states, seats)
    assert np.all(first.values == 0) and np.all(first.action == 0)
    assert np.all(np.sort(first.visits, axis=1) == [12, 12, 12, 13, 13, 13])
    rand = UCTSearch(75, seed=2, opponent="static", rollout_self="safe_random", tie_break="random")
    out = rand.search(states, seats)
    assert np.array_equal(out.visits, first.visits) and np.array_equal(out.values, first.values)
    assert set(out.action.tolist()) == set(range(6))  # 40 uniform draws among 6 tied actions
    again = UCTSearch(75, seed=2, opponent="static", rollout_self="safe_random", tie_break="random")
    assert np.array_equal(again.search(states, seats).action, out.action)


def test_random_tie_break_keeps_a_robust_child_whose_value_is_its_own():
    """Where no other root action has the robust child's mean value, both rules play the same move; an action the
    root filter removed is never drawn."""
    states = just_bombed(4)
    seats = np.zeros(4, dtype=np.int64)
    first = UCTSearch(75, seed=5, opponent="static").search(states, seats)
    rand = UCTSearch(75, seed=5, opponent="static", tie_break="random").search(states, seats)
    own = (first.values == first.values[np.arange(4), first.action][:, None]).sum(axis=1) == 1
    assert own.any()
    assert np.array_equal(rand.action[own], first.action[own])
    filtered = UCTSearch(6, seed=1, action_filter="safe", tie_break="random").search(states, seats)
    assert np.all(filtered.visits[np.arange(4), filtered.action] > 0)
    with pytest.raises(ValueError, match="tie_break: expected one of"):
        UCTSearch(10, tie_break="last")
