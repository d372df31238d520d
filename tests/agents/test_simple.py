"""SimpleAgent behaviour on drawn positions, and its symmetry between the two seats."""

from __future__ import annotations

import numpy as np

from pomrl.agents import MEMORY_SIZE, SIMPLE, act, reset_memory
from pomrl.agents.conformance import memory_to_json
from pomrl.agents.simple import simple_act
from pomrl.sim import make_rng, new_state, new_workspace, reset, step_ws
from pomrl.sim.constants import (
    AGENT0,
    AGENT1,
    AGENT_FIELDS,
    B_OWNER,
    BOMB_FIELDS,
    NCELLS,
    OFF_AGENTS,
    OFF_BOMBS,
    OFF_NBOMBS,
)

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


def _acts(s, seat, n=40, mem=None):
    out = set()
    for i in range(n):
        m = np.zeros(MEMORY_SIZE, dtype=np.int16) if mem is None else mem.copy()
        out.add(int(simple_act(s, seat, m, make_rng(i))))
    return out


def test_leaves_its_own_bomb(drawn):
    s = drawn(OPEN, bombs=[(3, 3, 0, 9, 2)], agents={0: {"ammo": 0}})
    assert _acts(s, 0) <= {1, 2, 3, 4}


def test_escapes_sideways_from_a_bomb_in_its_column(drawn):
    rows = list(OPEN)
    rows[1] = ". . . b . . . ."
    s = drawn(rows, bombs=[(1, 3, 1, 5, 2)])
    assert _acts(s, 0) == {2, 3, 4}  # only the direction of the bomb (Up) is unsafe (rules.md 9.1 find_safe)


def test_bombs_an_adjacent_enemy_only_with_ammo(drawn):
    rows = list(OPEN)
    rows[6] = ". . . . . . . ."
    rows[3] = ". . . 0 1 . . ."
    s = drawn(rows)
    assert _acts(s, 0) == {5}
    s = drawn(rows, agents={0: {"ammo": 0}})
    assert 5 not in _acts(s, 0)


def test_walks_to_a_power_up_two_cells_away(drawn):
    rows = list(OPEN)
    rows[5] = ". . . k . . . ."
    s = drawn(rows)
    assert _acts(s, 0) == {2}


def test_bombs_adjacent_wood_and_stops_without_ammo(drawn):
    rows = list(OPEN)
    rows[2] = ". . . + . . . ."
    s = drawn(rows)
    assert _acts(s, 0) == {5}
    s = drawn(rows, agents={0: {"ammo": 0}})
    assert _acts(s, 0) == {0}


def test_wander_avoids_recent_cells_and_updates_memory(drawn):
    s = drawn(OPEN)
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    rng = make_rng(0)
    a = simple_act(s, 0, mem, rng)
    assert a in (1, 2, 3, 4)
    assert memory_to_json(mem) == {"recently_visited_positions": [[3, 3]], "prev_direction": None}
    # with up, down and left recently visited, only right is left
    from pomrl.agents.conformance import memory_from_json

    memory_from_json({"recently_visited_positions": [[2, 3], [4, 3], [3, 2]], "prev_direction": None}, mem)
    assert _acts(s, 0, mem=mem) == {4}


def _swap_seats(s):
    """The same position with the two agents' ids exchanged (board codes, agent records, bomb owners)."""
    t = s.copy()
    board = t[:NCELLS]
    a0, a1 = board == AGENT0, board == AGENT1
    board[a0], board[a1] = AGENT1, AGENT0
    t[OFF_AGENTS : OFF_AGENTS + AGENT_FIELDS] = s[OFF_AGENTS + AGENT_FIELDS : OFF_AGENTS + 2 * AGENT_FIELDS]
    t[OFF_AGENTS + AGENT_FIELDS : OFF_AGENTS + 2 * AGENT_FIELDS] = s[OFF_AGENTS : OFF_AGENTS + AGENT_FIELDS]
    for k in range(s[OFF_NBOMBS]):
        t[OFF_BOMBS + k * BOMB_FIELDS + B_OWNER] = 1 - s[OFF_BOMBS + k * BOMB_FIELDS + B_OWNER]
    return t


def test_same_decision_from_either_seat():
    """Along SimpleAgent self-play games, seat 0 in a state decides like seat 1 in the seat-swapped state."""
    ws = new_workspace()
    s = new_state()
    rng = make_rng(11)
    mems = np.zeros((2, MEMORY_SIZE), dtype=np.int16)
    checked = 0
    for _ in range(6):
        reset(s, rng, 0)
        reset_memory(mems[0])
        reset_memory(mems[1])
        while checked < 3000 and not (s[OFF_AGENTS] == 0 or s[OFF_AGENTS + AGENT_FIELDS] == 0 or s[-2] >= 800):
            sw = _swap_seats(s)
            acts = []
            for seat in (0, 1):
                m1, m2 = mems[seat].copy(), mems[seat].copy()
                r1 = make_rng(checked)
                r2 = make_rng(checked)
                x = simple_act(s, seat, m1, r1)
                y = simple_act(sw, 1 - seat, m2, r2)
                assert x == y and r1[0] == r2[0] and (m1[:8] == m2[:8]).all()
                acts.append(act(SIMPLE, s, seat, mems[seat], rng))
                checked += 1
            step_ws(s, acts[0], acts[1], ws)
    assert checked >= 1000
