"""UCT on small drawn positions: it finds the obvious move, at every budget, reproducibly."""

from __future__ import annotations

import numpy as np
import pytest

from pomrl.mcts import UCTSearch, uct_search
from pomrl.sim.constants import BOMB_ACTION, DOWN, LEFT, OFF_STEP, RIGHT, STOP, UP
from pomrl.sim.core import is_done, new_state, step
from pomrl.sim.generate import reset
from pomrl.sim.jsonio import state_from_json
from pomrl.sim.rng import make_rng

_CODES = {".": 0, "#": 1, "x": 2, "b": 3, "f": 4, "0": 10, "1": 11}


def draw(picture: str, bombs=(), flames=(), ammo=(1, 1), blast=(2, 2), step_count=100) -> np.ndarray:
    """A state from an 8x8 picture: '.' passage, '#' rigid, 'x' wood, '0'/'1' agents (standing on any bomb
    listed at their cell), 'b' a bomb cell, 'f' a flame cell. ``bombs``: (row, col, owner, life, blast);
    ``flames``: (row, col, life)."""
    rows = [r.strip() for r in picture.strip().splitlines()]
    assert len(rows) == 8 and all(len(r) == 8 for r in rows), rows
    board = [[_CODES[ch] for ch in r] for r in rows]
    pos = {}
    for r, row in enumerate(rows):
        for c, ch in enumerate(row):
            if ch in "01":
                pos[int(ch)] = [r, c]
    agents = [
        {
            "agent_id": i,
            "is_alive": True,
            "position": pos[i],
            "ammo": ammo[i],
            "blast_strength": blast[i],
            "can_kick": False,
        }
        for i in range(2)
    ]
    return state_from_json(
        {
            "step_count": step_count,
            "board": board,
            "agents": agents,
            "bombs": [
                {"position": [r, c], "bomber_id": o, "life": lf, "blast_strength": bs, "moving_direction": None}
                for r, c, o, lf, bs in bombs
            ],
            "flames": [{"position": [r, c], "life": lf} for r, c, lf in flames],
            "items": [],
        }
    )


# the opponent is walled in at (7,7) without ammo in most positions, so it can neither interfere nor die
_BOXED = "......#1"

# agent 0 at (3,3) in a corridor, next to agent 1's bomb at (3,2) that explodes this step with reach 2:
# only Up (the gap at (2,3)) leaves the line; Right stays within reach, Left bumps into the bomb.
ESCAPE = draw(
    """
    ........
    ........
    ###.####
    ..b0....
    ########
    ........
    .......#
    """
    + _BOXED,
    bombs=[(3, 2, 1, 1, 3)],
    ammo=(1, 0),
)

# agent 0 at (3,3) with a burning cell to its right; everything else is harmless
FLAMES = draw(
    """
    ........
    ........
    ........
    ...0f...
    ........
    ........
    .......#
    """
    + _BOXED,
    flames=[(3, 4, 2)],
    ammo=(1, 0),
)

# agent 1 trapped in the corner pocket (0,0); agent 0 blocks its only exit at (1,0). A bomb there kills it
# (reach 1) while agent 0 walks away into the open board. Agent 1 has no ammo (it cannot blow itself up).
TRAP = draw(
    """
    1#......
    0.......
    ........
    ........
    ........
    ........
    ......#.
    .....#..
    """,
    ammo=(1, 0),
)

# agent 0 standing on its own fresh-ish bomb (life 3, reach 2) in a corridor, dead end on the left:
# it survives by going Up (then sideways at row 1) or Right three times.
ON_BOMB = draw(
    """
    ........
    ........
    ###.####
    ##.0....
    ########
    ........
    .......#
    """
    + _BOXED,
    bombs=[(3, 3, 0, 3, 3)],
    ammo=(0, 0),
)

# the two agents side by side in the open: a bomb kills a standing opponent (reach 1), not a random one
NEXT_TO = draw(
    """
    ........
    ........
    ........
    ...01...
    ........
    ........
    ........
    ........
    """
)

BUDGETS = (75, 150, 1000)
SEEDS = range(5)


@pytest.mark.parametrize("budget", BUDGETS)
def test_steps_out_of_the_bombs_line(budget):
    for seed in SEEDS:
        a, visits, values = uct_search(ESCAPE, 0, rollouts=budget, seed=seed)
        assert a == UP, (seed, visits, values)
        # every other action dies in this very step: exactly -1
        assert np.all(values[[STOP, DOWN, LEFT, RIGHT, BOMB_ACTION]] == -1.0)


@pytest.mark.parametrize("budget", BUDGETS)
def test_does_not_walk_into_flames(budget):
    for seed in SEEDS:
        a, visits, values = uct_search(FLAMES, 0, rollouts=budget, seed=seed)
        assert a != RIGHT
        assert values[RIGHT] == -1.0
        assert visits[RIGHT] == visits.min()


def _success_counts(state, good, seeds=range(20)):
    return [sum(uct_search(state, 0, rollouts=b, seed=k)[0] in good for k in seeds) for b in BUDGETS]


def test_bombs_the_trapped_enemy():
    """Random rollouts make the kill uncertain (the bomber may wander back into its own blast), so a small budget
    does not always see it; the number of seeds (of 20) that bomb grows with the budget and 1000 always do."""
    counts = _success_counts(TRAP, (BOMB_ACTION,))
    assert counts == sorted(counts) and counts[-1] == 20, counts
    assert counts[0] >= 6, counts  # better than the 1-in-6 of a random move
    a, visits, values = uct_search(TRAP, 0, rollouts=1000, seed=0)
    assert values[BOMB_ACTION] > 0.3 and values[BOMB_ACTION] == values.max()


def test_leaves_its_own_bomb():
    """Only a few 3-step sequences escape (Up, Up, sideways or Up; Right x3): more rollouts find them more often."""
    counts = _success_counts(ON_BOMB, (UP, RIGHT))
    assert counts == sorted(counts) and counts[-1] == 20, counts
    assert counts[0] >= 10, counts


def test_searches_for_seat_one():
    """The same escape with the roles of the seats swapped (board mirrored so the picture stays valid)."""
    swapped = draw(
        """
        ........
        ........
        ###.####
        ..b1....
        ########
        ........
        .......#
        ......#0
        """,
        bombs=[(3, 2, 0, 1, 3)],
        ammo=(0, 1),
    )
    for seed in SEEDS:
        assert uct_search(swapped, 1, rollouts=150, seed=seed)[0] == UP


def test_the_opponent_model_matters():
    """A search that knows its opponent stands still bombs it; one that models it as random (the paper) does not
    (the random opponent walks away, or bombs back)."""
    for budget in BUDGETS:
        static = [uct_search(NEXT_TO, 0, rollouts=budget, seed=k, opponent="static") for k in SEEDS]
        rand = [uct_search(NEXT_TO, 0, rollouts=budget, seed=k) for k in SEEDS]
        assert all(a == BOMB_ACTION for a, _, _ in static)
        assert sum(a == BOMB_ACTION for a, _, _ in rand) <= 2
        assert np.mean([q[BOMB_ACTION] for _, _, q in static]) > np.mean([q[BOMB_ACTION] for _, _, q in rand]) + 0.3
    for model in ("simple", "safe_random"):
        a, visits, values = uct_search(NEXT_TO, 0, rollouts=150, seed=0, opponent=model)
        assert visits.sum() == 150 and np.all(np.abs(values) <= 1)
        assert uct_search(ESCAPE, 0, rollouts=150, seed=0, opponent=model)[0] == UP
    # a static opponent in the tree but random in the rollouts: the bomb is worth less (the rollout opponent
    # may walk out of the blast once the tree ends)
    mixed = [uct_search(NEXT_TO, 0, rollouts=150, seed=k, opponent="static", rollout_opponent="random") for k in SEEDS]
    pure = [uct_search(NEXT_TO, 0, rollouts=150, seed=k, opponent="static") for k in SEEDS]
    assert np.mean([q[BOMB_ACTION] for _, _, q in mixed]) < np.mean([q[BOMB_ACTION] for _, _, q in pure]) - 0.2
    with pytest.raises(ValueError, match="opponent"):
        UCTSearch(75, opponent="minimax")
    with pytest.raises(ValueError, match="rollout_opponent"):
        UCTSearch(75, rollout_opponent="minimax")


def test_tie_mode_changes_the_value_of_a_double_death():
    """Both agents side by side in a closed corridor on an exploding bomb's line: every move is a double death,
    worth -1 in paper mode and 0 in reference mode."""
    s = draw(
        """
        ########
        ########
        ########
        ##01b###
        ########
        ........
        ........
        ........
        """,
        bombs=[(3, 4, 1, 1, 4)],
    )
    _, _, paper = uct_search(s, 0, rollouts=60, tie_mode="paper", seed=1)
    _, _, ref = uct_search(s, 0, rollouts=60, tie_mode="reference", seed=1)
    assert np.all(paper == -1.0)
    assert np.all(ref == 0.0)


def test_visits_sum_to_the_budget_and_the_action_is_the_robust_child():
    s = new_state()
    reset(s, make_rng(3), 1)
    for budget in (1, 5, 6, 75, 151):
        a, visits, values = uct_search(s, 0, rollouts=budget, seed=7)
        assert visits.sum() == budget
        assert visits[a] == visits.max()
        best = np.flatnonzero(visits == visits.max())
        assert values[a] == values[best].max()
        assert a == min(i for i in best if values[i] == values[best].max())
        assert np.all(np.abs(values) <= 1.0)


def test_reproducible_for_a_seed_and_different_across_seeds():
    s = new_state()
    reset(s, make_rng(5), 1)
    for _ in range(30):  # walk into a mid-game position with a fixed action sequence
        step(s, 4, 3)
        if is_done(s):
            break
    assert not is_done(s) and s[OFF_STEP] == 30
    r1 = uct_search(s, 1, rollouts=150, seed=11)
    r2 = uct_search(s, 1, rollouts=150, seed=11)
    r3 = uct_search(s, 1, rollouts=150, seed=12)
    assert r1[0] == r2[0] and np.array_equal(r1[1], r2[1]) and np.array_equal(r1[2], r2[2])
    assert not np.array_equal(r1[1], r3[1])
    # a searcher's streams advance: two calls on one searcher differ, a rebuilt searcher repeats them
    u = UCTSearch(150, seed=11)
    first, second = u.search(s, 1)[1], u.search(s, 1)[1]
    assert np.array_equal(first[0], r1[1]) and not np.array_equal(first, second)
    v = UCTSearch(150, seed=11)
    assert np.array_equal(v.search(s, 1)[1], first) and np.array_equal(v.search(s, 1)[1], second)


def test_batch_search_equals_per_slot_search():
    states = np.stack([ESCAPE, TRAP, FLAMES])
    seats = np.array([0, 0, 0])
    a, visits, values = UCTSearch(75, seed=4).search(states, seats)
    assert a.tolist()[:2] == [UP, BOMB_ACTION]
    assert np.all(visits.sum(axis=1) == 75)
    # slot b draws from stream b only: the batch result for slot 0 equals a batch-of-one search
    a0, v0, q0 = UCTSearch(75, seed=4).search(states[:1], seats[:1])
    assert a0[0] == a[0] and np.array_equal(v0[0], visits[0]) and np.array_equal(q0[0], values[0])


def test_depth_limits_the_horizon():
    """With depth 1 nothing but the first step is simulated: moves that survive it are worth exactly 0."""
    a, visits, values = uct_search(ESCAPE, 0, rollouts=60, depth=1, seed=0)
    assert a == UP and values[UP] == 0.0
    # on its own bomb with life 3, a 2-step horizon never sees the explosion: every value is 0
    _, _, values = uct_search(ON_BOMB, 0, rollouts=60, depth=2, seed=0)
    assert np.all(values == 0.0)


def test_rollout_policy_biases_the_searchers_rollout_actions():
    """Budget 6 expands each root action once and rolls it out with the leaf's probabilities. From its own bomb
    (life 3, reach 2), Right followed by Right, Right escapes; Right followed by Stops dies."""
    calls = []

    def always(action):
        def policy(states, seats):
            calls.append((states.shape, seats.tolist(), states[:, OFF_STEP].tolist()))
            p = np.zeros((states.shape[0], 6))
            p[:, action] = 1.0
            return p

        return policy

    _, visits, values = uct_search(ON_BOMB, 0, rollouts=6, depth=4, seed=0, rollout_policy=always(RIGHT))
    assert np.all(visits == 1) and values[RIGHT] == 0.0
    assert len(calls) == 6 and all(shape == (1, ON_BOMB.size) and seats == [0] for shape, seats, _ in calls)
    assert all(steps == [ON_BOMB[OFF_STEP] + 1] for _, _, steps in calls)  # the leaf is one step below the root
    _, _, values = uct_search(ON_BOMB, 0, rollouts=6, depth=4, seed=0, rollout_policy=always(STOP))
    assert values[RIGHT] == -1.0
    # a uniform policy still finds the escape, and the policy's output is validated
    uniform = lambda st, se: np.full((st.shape[0], 6), 1 / 6)  # noqa: E731
    assert uct_search(ESCAPE, 0, rollouts=75, seed=0, rollout_policy=uniform)[0] == UP
    with pytest.raises(ValueError, match="rollout_policy"):
        uct_search(ON_BOMB, 0, rollouts=6, rollout_policy=lambda st, se: np.ones((st.shape[0], 5)))


def test_bad_input_is_a_value_error():
    with pytest.raises(ValueError, match="rollouts"):
        UCTSearch(0)
    with pytest.raises(ValueError, match="depth"):
        UCTSearch(75, depth=0)
    with pytest.raises(ValueError, match="c:"):
        UCTSearch(75, c=float("nan"))
    with pytest.raises(ValueError, match="tie_mode"):
        UCTSearch(75, tie_mode="draw")
    with pytest.raises(ValueError, match="seat"):
        UCTSearch(75).search(ESCAPE, 2)
    with pytest.raises(ValueError, match="state"):
        UCTSearch(75).search(ESCAPE.astype(np.int32), 0)
    over = ESCAPE.copy()
    step(over, STOP, STOP)  # agent 0 dies in the blast
    assert is_done(over)
    with pytest.raises(ValueError, match="already over"):
        UCTSearch(75).search(over, 0)
