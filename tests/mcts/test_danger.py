"""is_danger on drawn boards: bombs and flames that can reach the player, an opponent within reach, quiet corners."""

from __future__ import annotations

import numpy as np
import pytest

from pomrl.mcts.danger import is_danger, is_danger_batch
from pomrl.sim.ascii import parse


def board(me=(3, 3), enemy=(7, 7), bombs=(), flames=(), rigid=(), enemy_blast=2, alive=1) -> np.ndarray:
    """An open board with agent 0 at ``me`` and agent 1 at ``enemy``; ``bombs``: (row, col, life, blast) owned by
    agent 1; ``flames``: (row, col) of life 2; ``rigid``: (row, col) walls."""
    grid = [["."] * 8 for _ in range(8)]
    for r, c in rigid:
        grid[r][c] = "#"
    for r, c, _, _ in bombs:
        grid[r][c] = "b"
    for r, c in flames:
        grid[r][c] = "f"
    grid[me[0]][me[1]] = "0"
    grid[enemy[0]][enemy[1]] = "1"
    lines = [" ".join(row) for row in grid]
    lines.append(f"agent0 alive={alive}")
    lines.append(f"agent1 blast={enemy_blast}")
    lines += [f"bomb {r},{c} owner=1 life={life} blast={bl}" for r, c, life, bl in bombs]
    return parse("\n".join(lines))


def test_quiet_corner_far_from_everything():
    s = parse("""
        0 . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . b . .
        . . . . . . . .
        . . . . . . . 1
    """)  # a fresh bomb (life 9, reach 1) at (5,5): it covers no cell next to either agent
    assert not is_danger(s, 0)
    assert not is_danger(s, 1)


@pytest.mark.parametrize(
    "bombs, rigid, expected",
    [
        ([(3, 4, 9, 2)], [], True),  # a fresh bomb right next to it: its blast covers the player's cell
        ([(3, 6, 9, 3)], [], True),  # reach 2 from (3,6) covers (3,4), a neighbouring cell
        ([(5, 3, 9, 2)], [], True),  # reach 1 from (5,3) covers (4,3), the cell below it
        ([(3, 7, 9, 3)], [], False),  # reach 2 from (3,7) stops at (3,5): two cells away
        ([(3, 5, 9, 4)], [(3, 4)], False),  # a rigid wall at (3,4) stops the ray (reach 3 would cover (3,3))
        ([(3, 5, 9, 4)], [], True),  # ... without the wall it does
    ],
)
def test_a_bomb_whose_blast_covers_the_cell_or_a_neighbour(bombs, rigid, expected):
    assert is_danger(board(bombs=bombs, rigid=rigid), 0) == expected


def test_flames_next_to_it_but_not_two_cells_away():
    assert is_danger(board(flames=[(3, 4)]), 0)
    assert is_danger(board(flames=[(2, 3)]), 0)
    assert not is_danger(board(flames=[(3, 5)]), 0)
    assert not is_danger(board(flames=[(1, 3)]), 0)


def test_the_opponent_within_its_blast_strength_plus_two():
    assert is_danger(board(enemy=(3, 4)), 0)  # adjacent
    assert is_danger(board(enemy=(3, 7)), 0)  # Manhattan 4 = blast 2 + 2
    assert not is_danger(board(enemy=(4, 7)), 0)  # 5
    assert is_danger(board(enemy=(4, 7), enemy_blast=3), 0)  # 5 = 3 + 2
    assert is_danger(board(enemy=(3, 4)), 1)  # symmetric for the other seat (same blast strengths)


def test_a_dead_player_is_never_in_danger():
    assert not is_danger(board(enemy=(3, 4), bombs=[(3, 2, 1, 2)], alive=0), 0)


def test_batch_equals_one_by_one():
    states = np.stack(
        [board(), board(enemy=(3, 4)), board(bombs=[(3, 6, 9, 3)]), board(flames=[(3, 5)]), board(enemy=(4, 7))]
    )
    seats = np.array([0, 0, 0, 0, 1])
    out = np.zeros(len(states), dtype=np.bool_)
    is_danger_batch(states, seats, out)
    assert out.tolist() == [bool(is_danger(s, q)) for s, q in zip(states, seats)] == [False, True, True, False, False]
