"""Drawing one game for the envs' ``render``: text through :func:`pomrl.sim.ascii.render`, or an RGB image."""

from __future__ import annotations

import numpy as np

from ..sim.ascii import render as ascii_render
from ..sim.constants import (
    A_ALIVE,
    A_COL,
    A_ROW,
    AGENT_FIELDS,
    B_COL,
    B_ROW,
    BOMB_FIELDS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_BOMBS,
    OFF_NBOMBS,
    N,
)

CELL_PX = 16
# colour of each board code (0 passage ... 11 agent 1)
_COLOURS = np.array(
    [
        (222, 214, 186),  # 0 passage
        (90, 90, 90),  # 1 rigid
        (150, 100, 50),  # 2 wood
        (222, 214, 186),  # 3 bomb (drawn on a passage background)
        (240, 120, 20),  # 4 flames
        (0, 0, 0),  # 5 fog (unused)
        (60, 170, 60),  # 6 extra bomb
        (200, 60, 60),  # 7 incr range
        (60, 90, 220),  # 8 kick
        (0, 0, 0),  # 9 dummy (unused)
        (222, 214, 186),  # 10 agent 0 (drawn on top)
        (222, 214, 186),  # 11 agent 1
    ],
    dtype=np.uint8,
)
_AGENT_COLOURS = ((30, 60, 200), (200, 30, 30))


def render_ansi(s: np.ndarray, seat: int | None = None) -> str:
    """The ASCII drawing of ``s`` (see :mod:`pomrl.sim.ascii`), with a last line naming the learner's seat."""
    text = ascii_render(s)
    if seat is not None:
        text += f"\n; learner plays agent{seat}"
    return text


def render_rgb(s: np.ndarray) -> np.ndarray:
    """An ``[8 * 16, 8 * 16, 3]`` uint8 image of ``s``: walls, wood, power-ups and flames as coloured cells,
    bombs as black squares, agents as blue (agent 0) / red (agent 1) squares."""
    board = np.asarray(s[OFF_BOARD : OFF_BOARD + N * N]).reshape(N, N)
    codes = np.clip(board, 0, len(_COLOURS) - 1)
    img = np.repeat(np.repeat(_COLOURS[codes], CELL_PX, axis=0), CELL_PX, axis=1)
    q = CELL_PX // 4
    for k in range(int(s[OFF_NBOMBS])):
        o = OFF_BOMBS + k * BOMB_FIELDS
        r, c = int(s[o + B_ROW]), int(s[o + B_COL])
        img[r * CELL_PX + q : (r + 1) * CELL_PX - q, c * CELL_PX + q : (c + 1) * CELL_PX - q] = 0
    for i in range(2):
        o = OFF_AGENTS + i * AGENT_FIELDS
        if s[o + A_ALIVE]:
            r, c = int(s[o + A_ROW]), int(s[o + A_COL])
            img[r * CELL_PX + 2 : (r + 1) * CELL_PX - 2, c * CELL_PX + 2 : (c + 1) * CELL_PX - 2] = _AGENT_COLOURS[i]
    return np.ascontiguousarray(img)
