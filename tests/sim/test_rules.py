"""One test per rule family, each on a small drawn position (rules.md §5-§6)."""

from __future__ import annotations

import numpy as np
import pytest

from pomrl.sim.ascii import parse
from pomrl.sim.constants import (
    FLAMES,
    INCR_RANGE,
    OFF_NBOMBS,
    PASSAGE,
    RESULT_INCOMPLETE,
    RESULT_TIE,
    RESULT_WIN,
    TIE_PAPER,
    TIE_REFERENCE,
)
from pomrl.sim.core import is_done, result, reward, step
from pomrl.sim.jsonio import state_to_json

STOP, UP, DOWN, LEFT, RIGHT, BOMB = range(6)


def board(s):
    return np.array(state_to_json(s)["board"])


def agent(s, i):
    return state_to_json(s)["agents"][i]


def bombs(s):
    return state_to_json(s)["bombs"]


def test_kick_boomerang_head_on():
    # a bomb moving right and a kicker moving left both aim at (1,2): the bomb is kicked back onto its own cell
    s = parse("""
        . . . . . . . .
        . b . 0 . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . 1 .
        . . . . . . . .
        agent0 kick=1
        bomb 1,1 owner=1 life=5 dir=right
    """)
    step(s, LEFT, STOP)
    assert agent(s, 0)["position"] == [1, 2]
    assert bombs(s) == [{"position": [1, 1], "bomber_id": 1, "life": 4, "blast_strength": 2, "moving_direction": LEFT}]
    step(s, STOP, STOP)
    assert bombs(s)[0]["position"] == [1, 0]  # it now flies the kicker's way


def test_kick_boomerang_needs_kick():
    s = parse("""
        . . . . . . . .
        . b . 0 . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . 1 .
        . . . . . . . .
        bomb 1,1 owner=1 life=5 dir=right
    """)
    step(s, LEFT, STOP)
    assert agent(s, 0)["position"] == [1, 3]  # both bounce ...
    assert bombs(s)[0]["position"] == [1, 1] and bombs(s)[0]["moving_direction"] is None  # ... and the bomb stops


def test_perpendicular_kick_is_a_diagonal_jump():
    s = parse("""
        . . . . . . . .
        . . b . . . . .
        . 0 . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . 1 .
        . . . . . . . .
        agent0 kick=1
        bomb 1,2 owner=1 life=5 dir=down
    """)
    step(s, RIGHT, STOP)
    assert agent(s, 0)["position"] == [2, 2]
    assert bombs(s)[0]["position"] == [2, 3]  # from (1,2) straight to (2,3)
    assert bombs(s)[0]["moving_direction"] == RIGHT


def test_agent_swap_bounces_and_following_succeeds():
    drawing = """
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . 0 1 . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
    """
    s = parse(drawing)
    step(s, RIGHT, LEFT)
    assert agent(s, 0)["position"] == [3, 3] and agent(s, 1)["position"] == [3, 4]
    s = parse(drawing)
    step(s, RIGHT, RIGHT)
    assert agent(s, 0)["position"] == [3, 4] and agent(s, 1)["position"] == [3, 5]
    s = parse(drawing)
    step(s, DOWN, DOWN)
    assert agent(s, 0)["position"] == [4, 3] and agent(s, 1)["position"] == [4, 4]


def test_same_target_bounces_both():
    s = parse("""
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . 0 . 1 . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
    """)
    step(s, RIGHT, LEFT)
    assert agent(s, 0)["position"] == [3, 3] and agent(s, 1)["position"] == [3, 5]


def test_chain_explosion_resolves_in_the_same_step():
    s = parse("""
        . . . . . . . .
        0 . . . . . . .
        . . . . . . . .
        . . . b b . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . 1
        . . . . . . . .
        agent0 ammo=0
        agent1 ammo=0
        bomb 3,3 owner=0 life=1 blast=2
        bomb 3,4 owner=1 life=8 blast=3
    """)
    step(s, STOP, STOP)
    assert s[OFF_NBOMBS] == 0
    b = board(s)
    # (3,6) is reached only by the second bomb's blast (strength 3 reaches 2 cells)
    for r, c in [(3, 2), (3, 3), (3, 4), (3, 5), (3, 6), (2, 4), (1, 4), (5, 4)]:
        assert b[r, c] == FLAMES, (r, c)
    assert b[3, 7] == PASSAGE and b[3, 1] == PASSAGE
    assert agent(s, 0)["ammo"] == 1 and agent(s, 1)["ammo"] == 1  # ammo is back in the explosion step


def test_blast_stops_at_first_wood_and_before_rigid():
    s = parse("""
        . . . . . . . .
        0 . . . . . . .
        . . . . . . . .
        . + + b . # . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . 1
        . . . . . . . .
        bomb 3,3 owner=0 life=1 blast=4
    """)
    step(s, STOP, STOP)
    b = board(s)
    assert b[3, 2] == FLAMES and b[3, 1] == 2  # first wood burns, the wood behind it survives
    assert b[3, 4] == FLAMES and b[3, 5] == 1 and b[3, 6] == PASSAGE


def _burn_out(s):
    n = 0
    while state_to_json(s)["flames"]:
        step(s, STOP, STOP)
        n += 1
    return n


def test_hidden_item_revealed_by_a_single_flame():
    s = parse("""
        . . . . . . . .
        0 . . . . . . .
        . . R b . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . 1
        . . . . . . . .
        bomb 2,3 owner=0 life=1 blast=2
    """)
    step(s, STOP, STOP)
    assert board(s)[2, 2] == FLAMES and state_to_json(s)["items"] == [[[2, 2], INCR_RANGE]]
    assert _burn_out(s) == 3
    assert board(s)[2, 2] == INCR_RANGE and state_to_json(s)["items"] == []


def test_hidden_item_destroyed_by_overlapping_flames():
    # the wood at (2,2) burnt one step ago (flame life 1, item still hidden); a second bomb hits the burning cell
    s = parse("""
        . . . . . . . .
        0 . . . . . . .
        . . f b . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . 1
        . . . . . . . .
        flame 2,2 life=1
        item 2,2 incr_range
        bomb 2,3 owner=0 life=1 blast=2
    """)
    step(s, STOP, STOP)
    assert sorted(f["life"] for f in state_to_json(s)["flames"] if f["position"] == [2, 2]) == [0, 2]
    step(s, STOP, STOP)  # the older flame dies: the item is revealed and immediately covered by the newer flame
    assert board(s)[2, 2] == FLAMES and state_to_json(s)["items"] == []
    _burn_out(s)
    assert board(s)[2, 2] == PASSAGE  # the power-up is gone


@pytest.mark.parametrize("tie_mode,expected", [(TIE_REFERENCE, 0), (TIE_PAPER, -1)])
def test_simultaneous_death_in_each_tie_mode(tie_mode, expected):
    s = parse("""
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . 0 b 1 . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        step 40
        bomb 3,4 owner=0 life=1 blast=2
    """)
    step(s, STOP, STOP)
    assert not agent(s, 0)["is_alive"] and not agent(s, 1)["is_alive"]
    assert is_done(s)
    assert result(s) == (RESULT_TIE, -1)
    assert reward(s, 0, tie_mode) == expected and reward(s, 1, tie_mode) == expected


def test_single_death_is_a_win_for_the_other():
    s = parse("""
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . 0 b . 1 .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        bomb 3,4 owner=0 life=1 blast=2
    """)
    step(s, STOP, STOP)
    assert result(s) == (RESULT_WIN, 1)
    for mode in (TIE_REFERENCE, TIE_PAPER):
        assert (reward(s, 0, mode), reward(s, 1, mode)) == (-1, 1)


@pytest.mark.parametrize("tie_mode", [TIE_REFERENCE, TIE_PAPER])
def test_timeout_at_800_is_a_tie_with_minus_one(tie_mode):
    s = parse("""
        . . . . . . . .
        . 0 . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . 1 .
        . . . . . . . .
        step 798
    """)
    step(s, STOP, STOP)
    assert not is_done(s) and result(s) == (RESULT_INCOMPLETE, -1) and reward(s, 0, tie_mode) == 0
    step(s, STOP, STOP)
    assert is_done(s) and result(s) == (RESULT_TIE, -1)
    assert reward(s, 0, tie_mode) == -1 and reward(s, 1, tie_mode) == -1


def test_walk_into_bomb_without_kick_is_blocked_and_with_kick_pushes():
    drawing = """
        . . . . . . . .
        . 0 b . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . 1 .
        . . . . . . . .
        agent0 kick={kick}
        bomb 1,2 owner=1 life=6
    """
    s = parse(drawing.format(kick=0))
    step(s, RIGHT, STOP)
    assert agent(s, 0)["position"] == [1, 1] and bombs(s)[0]["position"] == [1, 2]
    s = parse(drawing.format(kick=1))
    step(s, RIGHT, STOP)
    assert agent(s, 0)["position"] == [1, 2] and bombs(s)[0]["position"] == [1, 3]
    assert bombs(s)[0]["moving_direction"] == RIGHT


def test_bomb_timeline_and_flame_lifetime():
    s = parse("""
        . . . . . . . .
        . 0 . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . 1 .
        . . . . . . . .
    """)
    step(s, BOMB, STOP)  # laid during step 1
    assert bombs(s)[0]["life"] == 9 and agent(s, 0)["ammo"] == 0
    step(s, DOWN, STOP)
    step(s, LEFT, STOP)  # agent 0 at (2,0), out of the blast's cross
    for _ in range(6):
        step(s, STOP, STOP)
    assert bombs(s)[0]["life"] == 1  # after step 9 = t + 8
    step(s, STOP, STOP)  # step 10 = t + 9: explodes
    assert bombs(s) == [] and agent(s, 0)["ammo"] == 1 and board(s)[1, 1] == FLAMES
    assert _burn_out(s) == 3  # visible after steps 10, 11, 12; gone at the start of step 13
    assert agent(s, 0)["is_alive"]


def test_a_full_bomb_list_raises_instead_of_corrupting():
    from pomrl.sim.constants import MAX_BOMBS

    cells = [(r, c) for r in range(8) for c in range(8) if (r, c) not in {(0, 0), (7, 7)}][:MAX_BOMBS]
    lines = [". " * 8] * 8
    text = "\n".join(lines) + "\nagent0 pos=0,0 ammo=1\nagent1 pos=7,7\n"
    text += "\n".join(f"bomb {r},{c} life=9" for r, c in cells)
    s = parse(text)
    assert s[OFF_NBOMBS] == MAX_BOMBS
    before = s.copy()
    step(s.copy(), STOP, STOP)  # a full list is fine as long as nothing is added
    with pytest.raises(OverflowError, match="bomb list full"):
        step(s, BOMB, STOP)
    assert np.array_equal(s, before)  # raised before anything changed
