"""Property tests over random reachable states: the invariants of rules.md §2 hold after every step, the JSON
form round-trips exactly, and a copied state evolves exactly like its original."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pomrl.sim.ascii import parse, render
from pomrl.sim.constants import (
    AGENT0,
    AMMO_CAP,
    BLAST_CAP,
    BOMB,
    FLAMES,
    NUM_RIGID,
    RIGID,
    START_RANDOM_CORNERS,
    START_REFERENCE,
    STATE_SIZE,
    WOOD,
)
from pomrl.sim.core import is_done, step
from pomrl.sim.generate import reset
from pomrl.sim.jsonio import state_from_json, state_from_reference_json, state_to_json, state_to_reference_json
from pomrl.sim.rng import make_rng

# actions biased toward bombs and moves so that kicks, chains and deaths are frequent
actions = st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5)), min_size=1, max_size=80)
seeds = st.integers(0, 2**31 - 1)
modes = st.sampled_from([START_REFERENCE, START_RANDOM_CORNERS])


def new_game(seed, mode):
    s = np.zeros(STATE_SIZE, dtype=np.int16)
    reset(s, make_rng(seed), mode)
    return s


def check_invariants(s, prev_bombs_under_agents):
    d = state_to_json(s)
    board = np.array(d["board"])
    flame_cells = {tuple(f["position"]) for f in d["flames"]}
    bomb_cells = [tuple(b["position"]) for b in d["bombs"]]
    assert len(bomb_cells) == len(set(bomb_cells)), "at most one bomb per cell"
    for cell in flame_cells:
        assert board[cell] == FLAMES
    for r, c in zip(*np.nonzero(board == FLAMES)):
        assert (r, c) in flame_cells, "a Flames cell has a flame object"
    alive = [a for a in d["agents"] if a["is_alive"]]
    for a in alive:
        p = tuple(a["position"])
        assert p not in flame_cells, "no living agent on a flame"
        assert board[p] == AGENT0 + a["agent_id"]
        assert 0 <= a["ammo"] <= AMMO_CAP and 2 <= a["blast_strength"] <= BLAST_CAP
    for b in d["bombs"]:
        p = tuple(b["position"])
        assert p not in flame_cells, "no bomb on a flame"
        assert 1 <= b["life"] <= 9
        under = [a for a in alive if tuple(a["position"]) == p]
        if under:
            # only the agent that laid it and has not moved since; such a bomb is not moving
            assert under[0]["agent_id"] == b["bomber_id"] and b["moving_direction"] is None
            assert p in prev_bombs_under_agents or b["life"] == 9
        else:
            assert board[p] == BOMB
    for (r, c), _code in d["items"]:
        assert board[r, c] in (WOOD, FLAMES), "hidden items lie under wood or burning cells"
    assert (board == RIGID).sum() == NUM_RIGID  # rigid walls never change
    return {tuple(b["position"]) for b in d["bombs"]}


@settings(max_examples=60, deadline=None)
@given(seeds, modes, actions)
def test_invariants_hold_after_every_step(seed, mode, acts):
    s = new_game(seed, mode)
    under = check_invariants(s, set())
    for a0, a1 in acts:
        if is_done(s):
            break
        step(s, a0, a1)
        under = check_invariants(s, under)


@settings(max_examples=60, deadline=None)
@given(seeds, modes, actions)
def test_json_and_ascii_round_trip_exactly(seed, mode, acts):
    s = new_game(seed, mode)
    for a0, a1 in acts:
        if is_done(s):
            break
        step(s, a0, a1)
        assert np.array_equal(state_from_json(state_to_json(s)), s)
        assert np.array_equal(state_from_reference_json(state_to_reference_json(s)), s)
        assert np.array_equal(parse(render(s)), s)


@settings(max_examples=60, deadline=None)
@given(seeds, modes, actions, st.integers(0, 40))
def test_a_copy_evolves_like_its_original(seed, mode, acts, split):
    s = new_game(seed, mode)
    for a0, a1 in acts[:split]:
        if is_done(s):
            break
        step(s, a0, a1)
    c = s.copy()
    for a0, a1 in acts[split:]:
        if is_done(s):
            break
        step(s, a0, a1)
        step(c, a0, a1)
        assert np.array_equal(s, c)
