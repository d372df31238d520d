"""Layout of the per-game, per-seat agent memory row (``int16[MEMORY_SIZE]``).

The first :data:`MEM_PERSISTENT` entries carry over from one decision to the next within a game (SimpleAgent's
recent positions and previous chase direction); the rest is scratch space that a decision overwrites
(BFS distances, predecessors, queue, bomb map), so the hot path allocates nothing. Copying a game for search
needs only the persistent part, but copying the whole row is always correct.
:func:`pomrl.agents.reset_memory` clears the row at a game start.
"""

from __future__ import annotations

from pomrl.sim.constants import NCELLS

RECENT_LEN = 6  # SimpleAgent remembers up to 6 recently visited positions

MEM_NRECENT = 0  # how many recent positions are stored (0..6)
MEM_RECENT = 1  # RECENT_LEN cells (row * 8 + col), oldest first
MEM_PREV_DIR = MEM_RECENT + RECENT_LEN  # previous chase direction 1..4, 0 = none
MEM_PERSISTENT = MEM_PREV_DIR + 1

# scratch (overwritten by every decision)
SCR_DIST = MEM_PERSISTENT  # BFS distance per cell (UNREACHED / NOT_IN_WINDOW sentinels)
SCR_PREV = SCR_DIST + NCELLS  # BFS predecessor per cell, -1 none
SCR_QUEUE = SCR_PREV + NCELLS  # BFS / flood-fill queue
SCR_BBS = SCR_QUEUE + NCELLS  # bomb blast strength per cell (0 = no bomb), the observation's map
SCR_SEEN = SCR_BBS + NCELLS  # flood-fill marks / safe_random blast timing
SCR_AUX = SCR_SEEN + NCELLS  # a second per-cell scratch plane (safe_random)
SCR_SMALL = SCR_AUX + NCELLS  # 16 small slots (direction lists)
MEMORY_SIZE = SCR_SMALL + 16
