"""The 28 planes, the opponent tracker and the action mask on hand-made states and on reference games."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from pomrl.features import (
    NUM_PLANES,
    PLANE_NAMES,
    action_mask,
    action_mask_batch,
    featurize,
    featurize_batch,
    new_planes,
    new_tracker,
    new_trackers,
    reset_tracker,
    update_tracker,
    update_tracker_batch,
)
from pomrl.features.planes import T_AMMO, T_BLAST, T_EXTRA_BOMBS, T_KICK
from pomrl.sim import make_rng, new_state, new_workspace, reset, state_from_json, step, step_ws
from pomrl.sim.constants import A_AMMO, A_BLAST, A_KICK, AGENT_FIELDS, OFF_AGENTS
from pomrl.sim.rng import randint

DATA = Path(__file__).resolve().parents[1] / "data"
P = {name: i for i, name in enumerate(PLANE_NAMES)}


def make_state(rows, agents, bombs=(), flames=(), items=(), step_count=0):
    """A state from an 8-line picture: . passage, # rigid, w wood, e/i/k power-ups, 0/1 agents, b bomb, f flames."""
    codes = {".": 0, "#": 1, "w": 2, "b": 3, "f": 4, "e": 6, "i": 7, "k": 8, "0": 10, "1": 11}
    board = [[codes[ch] for ch in row] for row in rows]
    full_agents = []
    for i, a in enumerate(agents):
        d = {"agent_id": i, "is_alive": True, "ammo": 1, "blast_strength": 2, "can_kick": False}
        d.update(a)
        full_agents.append(d)
    return state_from_json(
        {
            "step_count": step_count,
            "board": board,
            "agents": full_agents,
            "bombs": [
                {"position": p, "bomber_id": o, "life": life, "blast_strength": bs, "moving_direction": md}
                for p, o, life, bs, md in bombs
            ],
            "flames": [{"position": p, "life": life} for p, life in flames],
            "items": [[p, c] for p, c in items],
        }
    )


ROWS = [
    "#w..e...",
    ".0.i....",
    "..k.....",
    "...b....",
    "....f...",
    "........",
    "......1.",
    "w......#",
]


def hand_state():
    return make_state(
        ROWS,
        agents=[
            {"position": [1, 1], "ammo": 3, "blast_strength": 4, "can_kick": True},
            {"position": [6, 6], "ammo": 0, "blast_strength": 5, "can_kick": True},
        ],
        bombs=[([3, 3], 1, 6, 5, 2)],
        flames=[([4, 4], 1), ([4, 4], 0)],
        step_count=200,
    )


def test_plane_names_are_28_and_distinct():
    assert NUM_PLANES == 28 and len(PLANE_NAMES) == 28 and len(set(PLANE_NAMES)) == 28


def test_board_and_bomb_and_flame_planes():
    s = hand_state()
    out = new_planes()
    featurize(s, new_tracker(), 0, out)
    assert out[P["rigid"], 0, 0] == 1 and out[P["rigid"], 7, 7] == 1 and out[P["rigid"]].sum() == 2
    assert out[P["wood"], 0, 1] == 1 and out[P["wood"], 7, 0] == 1 and out[P["wood"]].sum() == 2
    assert out[P["extra_bomb"], 0, 4] == 1 and out[P["extra_bomb"]].sum() == 1
    assert out[P["incr_range"], 1, 3] == 1 and out[P["incr_range"]].sum() == 1
    assert out[P["kick"], 2, 2] == 1 and out[P["kick"]].sum() == 1
    # passage: every cell showing code 0 (not agents, bombs, flames, walls, power-ups)
    assert out[P["passage"]].sum() == 64 - 2 - 2 - 3 - 2 - 1 - 1
    assert out[P["passage"], 1, 1] == 0 and out[P["passage"], 5, 5] == 1
    # the bomb at (3,3): life 6 -> 0.6, blast 5 -> 0.5, moving down
    assert out[P["bomb_life"], 3, 3] == pytest.approx(0.6) and out[P["bomb_life"]].sum() == pytest.approx(0.6)
    assert out[P["bomb_blast"], 3, 3] == pytest.approx(0.5) and out[P["bomb_blast"]].sum() == pytest.approx(0.5)
    assert out[P["bomb_moving_down"], 3, 3] == 1
    for d in ("up", "left", "right"):
        assert out[P[f"bomb_moving_{d}"]].sum() == 0
    # two flames on (4,4), lives 1 and 0: the youngest shows (1 + 1) / 3
    assert out[P["flame_life"], 4, 4] == pytest.approx(2 / 3) and out[P["flame_life"]].sum() == pytest.approx(2 / 3)
    assert np.all(out[P["time"]] == pytest.approx(200 / 800))


def test_planes_are_seat_relative():
    s = hand_state()
    t = new_tracker()
    a, b = new_planes(), new_planes()
    featurize(s, t, 0, a)
    featurize(s, t, 1, b)
    assert a[P["self_position"], 1, 1] == 1 and a[P["self_position"]].sum() == 1
    assert a[P["enemy_position"], 6, 6] == 1 and a[P["enemy_position"]].sum() == 1
    np.testing.assert_array_equal(a[P["self_position"]], b[P["enemy_position"]])
    np.testing.assert_array_equal(a[P["enemy_position"]], b[P["self_position"]])
    # self properties are exact; the enemy's come from the (fresh) tracker, not from the hidden state
    assert np.all(a[P["self_ammo"]] == pytest.approx(0.3))
    assert np.all(a[P["self_blast"]] == pytest.approx(0.4))
    assert np.all(a[P["self_kick"]] == 1)
    assert np.all(b[P["self_ammo"]] == 0) and np.all(b[P["self_blast"]] == pytest.approx(0.5))
    for x in (a, b):
        assert np.all(x[P["enemy_ammo"]] == pytest.approx(0.1))
        assert np.all(x[P["enemy_blast"]] == pytest.approx(0.2))
        assert np.all(x[P["enemy_kick"]] == 0)
        for k in (2, 3):
            for f in ("ammo", "blast", "kick"):
                assert np.all(x[P[f"agent{k}_{f}"]] == 0)
    # board planes do not depend on the seat
    np.testing.assert_array_equal(a[:13], b[:13])


def test_dead_agent_has_no_position():
    s = hand_state()
    s[OFF_AGENTS + AGENT_FIELDS] = 0  # agent 1 dead
    out = new_planes()
    featurize(s, new_tracker(), 0, out)
    assert out[P["enemy_position"]].sum() == 0 and out[P["self_position"]].sum() == 1


def _enemy_scene(enemy_cell_left):
    rows = ["........"] * 6 + ["....." + enemy_cell_left + "1.", "........"]
    rows[1] = ".0......"
    return make_state(rows, agents=[{"position": [1, 1]}, {"position": [6, 6]}])


@pytest.mark.parametrize("seat", [0, 1])
def test_tracker_learns_incr_range_pickup_then_bomb(seat):
    """The observer sees the enemy step onto IncrRange (blast 3), then lay a bomb (ammo 0)."""
    s = _enemy_scene("i")
    if seat == 1:  # mirror: the observer plays agent 1, the enemy is agent 0 next to the IncrRange
        s = make_state(
            [".i0....."] + ["........"] * 5 + ["......1.", "........"],
            agents=[{"position": [0, 2]}, {"position": [6, 6]}],
        )
    t = new_tracker()
    enemy = 1 - seat
    left = 3
    prev = s.copy()
    acts = [0, 0]
    acts[enemy] = left
    step(s, acts[0], acts[1])
    assert s[OFF_AGENTS + enemy * AGENT_FIELDS + A_BLAST] == 3  # the sim really picked it up
    update_tracker(t, prev, s, seat)
    assert t[T_BLAST] == 3 and t[T_AMMO] == 1 and t[T_KICK] == 0
    prev = s.copy()
    acts[enemy] = 5
    step(s, acts[0], acts[1])
    update_tracker(t, prev, s, seat)
    assert t[T_BLAST] == 3 and t[T_AMMO] == 0
    out = new_planes()
    featurize(s, t, seat, out)
    assert np.all(out[P["enemy_blast"]] == pytest.approx(0.3))
    assert np.all(out[P["enemy_ammo"]] == 0)


def test_tracker_learns_blast_from_a_laid_bomb():
    """An enemy whose blast strength (4) the observer never saw grow reveals it by laying a bomb."""
    s = make_state(
        [".0......"] + ["........"] * 5 + ["......1.", "........"],
        agents=[{"position": [0, 1]}, {"position": [6, 6], "blast_strength": 4, "ammo": 2}],
    )
    t = new_tracker()
    prev = s.copy()
    step(s, 0, 0)
    update_tracker(t, prev, s, 0)
    assert t[T_BLAST] == 2  # nothing seen yet
    prev = s.copy()
    step(s, 0, 5)
    update_tracker(t, prev, s, 0)
    assert t[T_BLAST] == 4
    # ammo is 1 + seen ExtraBomb pick-ups - bombs on the board: the observer cannot know about the hidden 2nd bomb
    assert t[T_AMMO] == 0


def test_tracker_learns_extra_bomb_and_kick_pickups():
    s = _enemy_scene("e")
    t = new_tracker()
    prev = s.copy()
    step(s, 0, 3)
    update_tracker(t, prev, s, 0)
    assert t[T_EXTRA_BOMBS] == 1 and t[T_AMMO] == 2
    s = _enemy_scene("k")
    reset_tracker(t)
    prev = s.copy()
    step(s, 0, 3)
    update_tracker(t, prev, s, 0)
    assert t[T_KICK] == 1 and t[T_AMMO] == 1


def test_tracker_learns_kick_from_a_seen_kick():
    """An enemy that can kick (never seen picking Kick up) kicks a still bomb: the observer learns it."""
    s = make_state(
        [".0......"] + ["........"] * 5 + ["....b1..", "........"],
        agents=[{"position": [0, 1]}, {"position": [6, 5], "can_kick": True}],
        bombs=[([6, 4], 0, 8, 2, None)],
    )
    t = new_tracker()
    prev = s.copy()
    step(s, 0, 3)
    assert s[OFF_AGENTS + AGENT_FIELDS + 2] == 4  # the enemy entered the bomb's cell
    update_tracker(t, prev, s, 0)
    assert t[T_KICK] == 1


def _load_games(name):
    with gzip.open(DATA / name, "rt") as f:
        return [json.loads(line) for line in f]


@pytest.mark.parametrize("name", ["random_vs_simple.jsonl.gz", "random_vs_random.jsonl.gz"])
def test_tracker_matches_the_hidden_values_over_reference_games(name):
    """From a game start, the tracked enemy ammo / blast / kick equal the true (hidden) values at every step."""
    games = _load_games(name)
    checked = 0
    grown = {"ammo": 0, "blast": 0}
    for g in games:
        prev = state_from_json(g["init"])
        trackers = new_trackers(2)
        for st in g["steps"]:
            s = state_from_json(st["s"])
            for seat in (0, 1):
                update_tracker(trackers[seat], prev, s, seat)
                eo = OFF_AGENTS + (1 - seat) * AGENT_FIELDS
                truth = (int(s[eo + A_AMMO]), int(s[eo + A_BLAST]), int(s[eo + A_KICK]))
                assert (int(trackers[seat, T_AMMO]), int(trackers[seat, T_BLAST]), int(trackers[seat, T_KICK])) == truth
                grown["ammo"] += truth[0] > 1
                grown["blast"] += truth[1] > 2
                checked += 1
            prev = s
    assert checked > 900 and grown["blast"] > 20  # the games do exercise IncrRange pick-ups
    if "simple" in name:
        assert grown["ammo"] > 20  # and ExtraBomb pick-ups


def _random_states(n, seed):
    rng = make_rng(seed)
    ws = new_workspace()
    prev = np.zeros((n, new_state().shape[0]), dtype=np.int16)
    states = np.zeros_like(prev)
    s = new_state()
    reset(s, rng, 1)
    i = 0
    while i < n:
        if s[OFF_AGENTS] == 0 or s[OFF_AGENTS + AGENT_FIELDS] == 0:
            reset(s, rng, 1)
        p = s.copy()
        step_ws(s, randint(rng, 6), randint(rng, 6), ws)
        prev[i], states[i] = p, s
        i += 1
    return prev, states


def test_values_in_unit_interval_and_batched_equals_unbatched():
    prev, states = _random_states(300, seed=5)
    seats = (np.arange(300) % 2).astype(np.int64)
    trackers = new_trackers(300)
    update_tracker_batch(trackers, prev, states, seats)
    out = new_planes(300)
    featurize_batch(states, trackers, seats, out)
    assert out.dtype == np.float32 and out.min() >= 0.0 and out.max() <= 1.0
    assert out[:, P["bomb_life"]].max() > 0 and out[:, P["flame_life"]].max() > 0  # the sample has bombs / flames
    masks = np.zeros((300, 6), dtype=np.bool_)
    action_mask_batch(states, seats, masks)
    one = new_planes()
    m6 = np.zeros(6, dtype=np.bool_)
    for b in range(300):
        t = new_tracker()
        update_tracker(t, prev[b], states[b], seats[b])
        np.testing.assert_array_equal(t, trackers[b])
        featurize(states[b], t, seats[b], one)
        np.testing.assert_array_equal(one, out[b])
        action_mask(states[b], seats[b], m6)
        np.testing.assert_array_equal(m6, masks[b])


def test_featurize_overwrites_the_buffer():
    s = hand_state()
    out = np.full((NUM_PLANES, 8, 8), 7.0, dtype=np.float32)
    featurize(s, new_tracker(), 0, out)
    assert out.max() <= 1.0


def test_action_mask():
    s = make_state(
        ["0w......", "#.......", "........", "........", "........", "........", "......1.", "........"],
        agents=[{"position": [0, 0], "ammo": 1}, {"position": [6, 6], "ammo": 0}],
    )
    m = np.zeros(6, dtype=np.bool_)
    action_mask(s, 0, m)
    # Stop; Up off the board; Down into rigid; Left off the board; Right into wood; Bomb with ammo 1
    assert m.tolist() == [True, False, False, False, False, True]
    action_mask(s, 1, m)
    assert m.tolist() == [True, True, True, True, True, False]  # no ammo
    # standing on a bomb: Bomb masked
    s2 = make_state(
        ["0.......", "........", "........", "........", "........", "........", "......1.", "........"],
        agents=[{"position": [0, 0], "ammo": 2}, {"position": [6, 6]}],
        bombs=[([0, 0], 0, 5, 2, None)],
    )
    action_mask(s2, 0, m)
    assert m.tolist() == [True, False, True, False, True, False]
    # dead: only Stop
    s2[OFF_AGENTS] = 0
    action_mask(s2, 0, m)
    assert m.tolist() == [True, False, False, False, False, False]
