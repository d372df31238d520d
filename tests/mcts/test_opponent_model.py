"""The learned opponent model: compiled forward = torch forward, it learns SimpleAgent, the search runs with it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pomrl.agents import MEMORY_SIZE, SIMPLE, act
from pomrl.mcts import UCTSearch
from pomrl.mcts.opponent_learner import OpponentModelLearner, OpponentNet
from pomrl.mcts.opponent_model import (
    CATEGORIES,
    NUM_FEATURES,
    OFF_SCALARS,
    OFF_THREAT,
    RADIUS,
    SIDE,
    learned_logits_batch,
)
from pomrl.sim.ascii import parse
from pomrl.sim.constants import OFF_NBOMBS, START_RANDOM_CORNERS
from pomrl.sim.core import is_done, new_state, step
from pomrl.sim.generate import reset
from pomrl.sim.rng import make_rng


def played_states(n: int, seed: int = 0) -> np.ndarray:
    """``n`` live states from random-vs-random games (bombs, flames, power-ups on the board)."""
    g = np.random.default_rng(seed)
    out = []
    game = 0
    while len(out) < n:
        s = new_state()
        reset(s, make_rng(seed * 1000 + game), START_RANDOM_CORNERS)
        game += 1
        while not is_done(s) and len(out) < n:
            step(s, int(g.integers(6)), int(g.integers(6)))
            if not is_done(s):
                out.append(s.copy())
    return np.stack(out)


def _window_index(dr: int, dc: int) -> int:
    return (dr + RADIUS) * SIDE + dc + RADIUS


def test_features_of_a_drawn_view():
    s = parse("""
        . . . + . . . .
        . . # 1 b . . .
        . . . . . . . .
        . . . 0 . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        agent1 ammo=0 blast=3
        bomb 1,4 owner=1 life=2 blast=2
    """)
    x = OpponentModelLearner(steps=0).features(s[None], np.array([1]))[0].numpy()
    assert x.shape == (NUM_FEATURES,)

    def category(dr, dc):
        one_hot = x[_window_index(dr, dc) * CATEGORIES :][:CATEGORIES]
        assert one_hot.sum() == 1
        return int(one_hot.argmax())

    assert category(0, 0) == 0 and category(1, 1) == 0  # itself, open passage
    assert category(-1, 0) == 2 and category(0, -1) == 1 and category(0, 1) == 6  # wood, rigid, a bomb of life 2
    assert category(2, 0) == 5  # the other player
    assert category(-2, 0) == 1 and category(-3, -3) == 1  # off the board counts as rigid
    threat = {(dr, dc): x[OFF_THREAT + _window_index(dr, dc)] for dr, dc in [(0, 0), (0, 1), (1, 1), (1, 0)]}
    assert threat == {(0, 0): 1, (0, 1): 1, (1, 1): 1, (1, 0): 0}  # the bomb's reach 1 covers (2,4), not (2,3)
    assert x[OFF_SCALARS] == 0 and x[OFF_SCALARS + 1] == pytest.approx(0.3)  # no ammo; blast 3
    assert x[OFF_SCALARS + 3] == pytest.approx(2 / 7) and x[OFF_SCALARS + 4] == 0  # the other is 2 rows down
    assert x.sum() == pytest.approx(49 + 5 + 0.3 + 2 / 7)  # 49 cells, 5 threatened cells, the scalars


def test_compiled_forward_equals_torch():
    torch.manual_seed(0)
    net = OpponentNet(hidden=16)
    with torch.no_grad():
        net.out.weight.normal_()
        net.out.bias.normal_()
    w = net.flat_weights()
    states = played_states(200, seed=1)
    seats = np.arange(200, dtype=np.int64) % 2
    out = np.zeros((200, 6))
    learned_logits_batch(states, seats, w, out)
    learner = OpponentModelLearner(steps=0)
    with torch.no_grad():
        ref = net(learner.features(states, seats)).double().numpy()
    assert (states[:, OFF_NBOMBS] > 0).mean() > 0.5  # the states have bombs (threat features in use)
    np.testing.assert_allclose(out, ref, rtol=1e-4, atol=1e-4)
    assert np.abs(ref).max() > 1.0


def test_it_learns_simple_agent_better_than_chance():
    """2,500 SimpleAgent moves (the compiled agent, fresh memory, on states of random games): trained on 2,000 the
    model predicts the other 500 far better than the most frequent action does."""
    states = played_states(2500, seed=2)
    seats = np.random.default_rng(0).integers(0, 2, len(states))
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    rng = make_rng(3)
    acts = np.array([act(SIMPLE, s, int(q), mem, rng) for s, q in zip(states, seats)])
    learner = OpponentModelLearner(steps=2, seed=0)
    for _ in range(8):
        for i in range(0, 2000, 250):
            learner.update(states[i : i + 250], seats[i : i + 250], acts[i : i + 250])
    acc = learner.update(states[2000:], seats[2000:], acts[2000:])  # accuracy before learning from them
    majority = np.bincount(acts[2000:], minlength=6).max() / 500
    assert acc > majority + 0.25, (acc, majority)
    # the compiled model (the search's weights) predicts the same
    out = np.zeros((500, 6))
    learned_logits_batch(states[2000:], seats[2000:].astype(np.int64), learner.weights, out)
    assert (out.argmax(1) == acts[2000:]).mean() > majority + 0.2


def test_the_search_runs_with_it():
    states = played_states(6, seed=4)
    seats = np.arange(6) % 2
    learner = OpponentModelLearner(steps=0)
    # untrained = uniform logits: exactly the paper's random opponent (same draws from the same streams)
    a = UCTSearch(50, seed=2, opponent="learned", opponent_weights=learner.weights).search(states, seats)
    b = UCTSearch(50, seed=2, opponent="random").search(states, seats)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    # the search reads the weights in place: a model that always plays Bomb changes the search
    search = UCTSearch(50, seed=2, opponent="learned", opponent_weights=learner.weights)
    learner.weights[-1] = 30.0  # b2[Bomb]
    c = search.search(states, seats)
    assert not np.array_equal(c[2], b[2])
    assert np.all(c[1].sum(1) == 50)
    with pytest.raises(ValueError, match="opponent_weights"):
        UCTSearch(10, opponent="learned")
    with pytest.raises(ValueError, match="opponent_weights"):
        UCTSearch(10, opponent="learned", opponent_weights=np.zeros(100, dtype=np.float32))
