"""Constants and the compact state layout of the Mini-Pommerman simulator (OneVsOne-v0, 8x8, 2 players).

A game state is ONE flat ``int16`` vector of length :data:`STATE_SIZE`; a batch of games is a ``[B, STATE_SIZE]``
array. Copying a state is a single memcpy (``dst[:] = src``), which is what makes tree search cheap.

Layout (all offsets are module constants; cells are numbered ``cell = row * 8 + col``)::

    [OFF_BOARD  : +64 ]  board codes (rules.md §1): 0 Passage, 1 Rigid, 2 Wood, 3 Bomb, 4 Flames,
                         6 ExtraBomb, 7 IncrRange, 8 Kick, 10 Agent0, 11 Agent1
    [OFF_ITEMS  : +64 ]  power-up code hidden under a cell (6/7/8), 0 if none (the reference ``items`` map)
    [OFF_FLAMES : +192]  flame objects per cell, counted by remaining life: flames[cell * 3 + life], life 0..2.
                         Several flames may share a cell (rules.md §2); every rule of §6.1 depends only on the
                         multiset of lives on each cell, so this is exact. Capacity: a cell receives at most one
                         new flame per step and a flame lives 3 steps, so real play never has more than one flame
                         per (cell, life) pair; counts are int16, so loaded states may hold more.
    [OFF_AGENTS : +12 ]  2 agents x (ALIVE, ROW, COL, AMMO, BLAST, KICK)
    [OFF_NBOMBS : +1  ]  number of bombs in the ordered bomb list
    [OFF_BOMBS  : +MAX_BOMBS*6]  bombs in creation order, each (ROW, COL, OWNER, LIFE, BLAST, DIR), DIR 0 = still
    [OFF_STEP   : +1  ]  step_count
    [OFF_NFLAMES: +1  ]  total number of flame objects (lets the step skip the flame pass when there are none)

Capacities: :data:`MAX_BOMBS` = 32. In real play an agent owns at most ammo + bombs-in-flight <= 1 + 10 power-ups
= 11 bombs, so two agents never exceed 22. A step that would exceed the capacity raises ``OverflowError``
(``"bomb list full"``); loading a state with more bombs raises ``ValueError`` naming ``bombs``.
"""

from __future__ import annotations

N = 8  # board side
NCELLS = N * N
MAX_STEPS = 800  # episode ends when step_count >= 800
NUM_AGENTS = 2
NUM_ACTIONS = 6

# board codes (the reference's Item enum)
PASSAGE, RIGID, WOOD, BOMB, FLAMES, FOG = 0, 1, 2, 3, 4, 5
EXTRA_BOMB, INCR_RANGE, KICK = 6, 7, 8
AGENT_DUMMY, AGENT0, AGENT1 = 9, 10, 11
VALID_BOARD_CODES = (PASSAGE, RIGID, WOOD, BOMB, FLAMES, EXTRA_BOMB, INCR_RANGE, KICK, AGENT0, AGENT1)
POWERUPS = (EXTRA_BOMB, INCR_RANGE, KICK)

# actions (and bomb moving directions 1..4)
STOP, UP, DOWN, LEFT, RIGHT, BOMB_ACTION = 0, 1, 2, 3, 4, 5
ACTION_NAMES = ("Stop", "Up", "Down", "Left", "Right", "Bomb")
DR = (0, -1, 1, 0, 0, 0)  # row delta per action
DC = (0, 0, 0, -1, 1, 0)  # col delta per action

# generation (rules.md §3)
NUM_RIGID = 16
NUM_WOOD = 16
NUM_ITEMS = 10
INIT_AMMO = 1
INIT_BLAST = 2
AMMO_CAP = 10
BLAST_CAP = 10
BOMB_LIFE = 10  # at creation; ticked in the laying step, so first seen as 9
FLAME_LIFE = 2

# layout
MAX_BOMBS = 32
FLAME_LIVES = 3
AGENT_FIELDS = 6
A_ALIVE, A_ROW, A_COL, A_AMMO, A_BLAST, A_KICK = 0, 1, 2, 3, 4, 5
BOMB_FIELDS = 6
B_ROW, B_COL, B_OWNER, B_LIFE, B_BLAST, B_DIR = 0, 1, 2, 3, 4, 5

OFF_BOARD = 0
OFF_ITEMS = OFF_BOARD + NCELLS
OFF_FLAMES = OFF_ITEMS + NCELLS
OFF_AGENTS = OFF_FLAMES + NCELLS * FLAME_LIVES
OFF_NBOMBS = OFF_AGENTS + NUM_AGENTS * AGENT_FIELDS
OFF_BOMBS = OFF_NBOMBS + 1
OFF_STEP = OFF_BOMBS + MAX_BOMBS * BOMB_FIELDS
OFF_NFLAMES = OFF_STEP + 1
STATE_SIZE = OFF_NFLAMES + 1

# game modes (named options; see docs and architecture.md "Game modes")
START_MODES = {"reference": 0, "random_corners": 1}
TIE_MODES = {"reference": 0, "paper": 1}
START_REFERENCE, START_RANDOM_CORNERS = 0, 1
TIE_REFERENCE, TIE_PAPER = 0, 1

# results
RESULT_INCOMPLETE, RESULT_WIN, RESULT_TIE = 0, 1, 2
RESULT_NAMES = ("Incomplete", "Win", "Tie")


def start_mode_id(name: str) -> int:
    """Map a start-position mode name (``reference`` | ``random_corners``) to its id; ValueError otherwise."""
    if name not in START_MODES:
        raise ValueError(f"unknown start mode {name!r}; expected one of {sorted(START_MODES)}")
    return START_MODES[name]


def tie_mode_id(name: str) -> int:
    """Map a tie-reward mode name (``reference`` | ``paper``) to its id; ValueError otherwise."""
    if name not in TIE_MODES:
        raise ValueError(f"unknown tie mode {name!r}; expected one of {sorted(TIE_MODES)}")
    return TIE_MODES[name]
