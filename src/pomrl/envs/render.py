"""Drawing one game for the envs' ``render``: text through :func:`pomrl.sim.ascii.render`, an RGB picture
through :func:`pomrl.sim.render.render_rgb` (the same picture ``pomrl.play`` puts in GIFs)."""

from __future__ import annotations

import numpy as np

from ..sim.ascii import render as ascii_render
from ..sim.render import render_rgb as _sim_render_rgb


def render_ansi(s: np.ndarray, seat: int | None = None) -> str:
    """The ASCII drawing of ``s`` (see :mod:`pomrl.sim.ascii`), with a last line naming the learner's seat."""
    text = ascii_render(s)
    if seat is not None:
        text += f"\n; learner plays agent{seat}"
    return text


def render_rgb(s: np.ndarray) -> np.ndarray:
    """An ``[H, W, 3]`` uint8 picture of ``s`` (walls, wood, power-ups, bombs with timers, flames, agents)."""
    return np.ascontiguousarray(_sim_render_rgb(s))
