"""Board generation (rules.md §3) and the start-position modes."""

from __future__ import annotations

from collections import Counter

import numpy as np

from pomrl.sim.constants import (
    AGENT0,
    AGENT1,
    EXTRA_BOMB,
    INCR_RANGE,
    KICK,
    NUM_ITEMS,
    NUM_RIGID,
    NUM_WOOD,
    PASSAGE,
    RIGID,
    START_RANDOM_CORNERS,
    START_REFERENCE,
    STATE_SIZE,
    WOOD,
)
from pomrl.sim.generate import _unreachable_passages, reset
from pomrl.sim.jsonio import state_to_json
from pomrl.sim.rng import make_rng

BREATHING = [(1, 2), (1, 3), (2, 1), (3, 1), (6, 5), (6, 4), (5, 6), (4, 6)]


def boards(n, seed, mode):
    rng = make_rng(seed)
    out = []
    for _ in range(n):
        s = np.zeros(STATE_SIZE, dtype=np.int16)
        reset(s, rng, mode)
        out.append(s)
    return out


def test_reference_boards_follow_the_generation_rules():
    items = Counter()
    for s in boards(300, 0, START_REFERENCE):
        d = state_to_json(s)
        b = np.array(d["board"])
        assert (b == RIGID).sum() == NUM_RIGID and (b == WOOD).sum() == NUM_WOOD
        walls = (b == RIGID) | (b == WOOD)
        assert np.array_equal(b == RIGID, (b == RIGID).T) and np.array_equal(b == WOOD, (b == WOOD).T)
        assert not walls.diagonal().any()
        assert all(b[p] == PASSAGE for p in BREATHING)
        assert b[1, 1] == AGENT0 and b[6, 6] == AGENT1
        assert d["agents"][0]["position"] == [1, 1] and d["agents"][1]["position"] == [6, 6]
        assert all(a["ammo"] == 1 and a["blast_strength"] == 2 and not a["can_kick"] for a in d["agents"])
        assert len(d["items"]) == NUM_ITEMS and all(b[tuple(p)] == WOOD for p, _ in d["items"])
        assert _unreachable_passages(s[:64]) <= 4
        assert d["bombs"] == [] and d["flames"] == [] and d["step_count"] == 0
        items.update(code for _, code in d["items"])
    # the three power-ups are equally likely: 3000 draws, each expected 1000 (binomial sd ~26)
    for code in (EXTRA_BOMB, INCR_RANGE, KICK):
        assert 880 < items[code] < 1120


def test_same_seed_same_boards_and_different_seed_different_boards():
    a, b, c = boards(20, 7, START_REFERENCE), boards(20, 7, START_REFERENCE), boards(20, 8, START_REFERENCE)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


def test_random_corners_puts_agents_in_opposite_random_corners():
    corners = Counter()
    for s in boards(400, 3, START_RANDOM_CORNERS):
        d = state_to_json(s)
        p0, p1 = (tuple(a["position"]) for a in d["agents"])
        assert p0 in {(1, 1), (1, 6), (6, 1), (6, 6)}
        assert p1 == (7 - p0[0], 7 - p0[1])
        b = np.array(d["board"])
        assert b[p0] == AGENT0 and b[p1] == AGENT1
        assert (b == RIGID).sum() == NUM_RIGID and len(d["items"]) == NUM_ITEMS
        corners[p0] += 1
    assert len(corners) == 4 and min(corners.values()) > 60  # uniform: 100 expected each
