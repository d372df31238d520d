"""safe_random: the actions it refuses, and that it does not kill itself."""

from __future__ import annotations

import numpy as np

from pomrl.agents import MEMORY_SIZE
from pomrl.agents.match import play_games, summarize
from pomrl.agents.safe_random import blast_cover, safe_random_act
from pomrl.sim import make_rng

OPEN = [
    ". . . . . . . .",
    ". . . . . . . .",
    ". . . . . . . .",
    ". . . 0 . . . .",
    ". . . . . . . .",
    ". . . . . . . .",
    ". . . . . . . 1",
    ". . . . . . . .",
]


def _acts(s, seat=0, n=80):
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    rng = make_rng(1)
    return [int(safe_random_act(s, seat, mem, rng)) for _ in range(n)]


def _cells(mask):
    return {q for q in range(64) if (int(mask) >> q) & 1}


def test_blast_cover_stops_at_rigid_and_wood(drawn):
    s = drawn(
        ["0 . + . . . . .", ". . . . . . . .", "# . . . . . . .", *OPEN[3:6], ". . . . . . . 1", ". . . . . . . ."]
    )
    board = s[:64]
    assert _cells(blast_cover(board, 0, 4)) == {0, 1, 2, 8}  # right: stops at (destroys) the wood
    assert _cells(blast_cover(board, 8, 3)) == {8, 0, 9, 10}  # (2,0) is rigid: the ray down stops before it


def test_never_walks_into_flames(drawn):
    rows = list(OPEN)
    rows[2] = ". . . f . . . ."
    rows[3] = ". . f 0 f . . ."
    s = drawn(rows)
    assert set(_acts(s)) == {0, 2, 5}


def test_leaves_the_cross_of_a_bomb_about_to_explode(drawn):
    rows = list(OPEN)
    rows[3] = ". . . 0 b . . ."
    s = drawn(rows, bombs=[(3, 4, 1, 1, 2)])
    assert set(_acts(s)) == {1, 2, 3}  # Right is blocked by the bomb, so it would stay and burn


def test_sees_chain_reactions(drawn):
    rows = list(OPEN)
    rows[3] = ". . . 0 . b b ."
    # the bomb two cells away (reach 2) explodes in 8 steps, but the one beyond explodes next step and sets it off
    s = drawn(rows, bombs=[(3, 5, 1, 8, 3), (3, 6, 1, 1, 2)])
    assert set(_acts(s)) == {1, 2, 3}
    s2 = drawn(rows, bombs=[(3, 5, 1, 8, 3), (3, 6, 1, 7, 2)])
    assert 0 in set(_acts(s2))  # without the chain, standing still is fine for now


def test_no_bomb_without_an_escape(drawn):
    rows = [
        "0 . . # . . . .",
        "# # # # . . . .",
        *OPEN[2:3],
        ". . . . . . . .",
        *OPEN[4:],
    ]
    s = drawn(rows, agents={0: {"blast_strength": 4}})
    acts = _acts(s, n=200)
    assert 5 not in acts and set(acts) <= {0, 1, 2, 3, 4}
    s = drawn(rows, agents={0: {"blast_strength": 2}})
    assert 5 in set(_acts(s, n=200))  # with reach 1 it can hide at (0, 2)


def test_does_not_kill_itself_against_static():
    """Against a static player every loss would be a suicide: none in 100 seeded games."""
    res = summarize(play_games("safe_random", "static", 100, seed=3))
    assert res["loss"] == 0 and res["tie_double_death"] == 0
    assert res["win"] > 50
