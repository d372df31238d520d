"""RGB pictures of a state (no game logic): ``render_rgb(state) -> uint8 [H, W, 3]`` and ``save_gif(frames, path)``.

Passages are light, rigid walls dark grey, wood brown (with a small mark when it hides a power-up), power-ups are
coloured tiles with their letter (a ExtraBomb, r IncrRange, k Kick), bombs are black discs showing their life
(and an arrow when moving), flames orange with their remaining life, agent 0 blue and agent 1 red (a cross when
dead). A status bar under the board shows the step and each agent's ammo, blast strength and kick.
"""

from __future__ import annotations

import numpy as np

from .constants import (
    A_ALIVE,
    A_AMMO,
    A_BLAST,
    A_COL,
    A_KICK,
    A_ROW,
    AGENT_FIELDS,
    B_COL,
    B_DIR,
    B_LIFE,
    B_ROW,
    BOMB_FIELDS,
    EXTRA_BOMB,
    FLAMES,
    INCR_RANGE,
    KICK,
    NCELLS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_BOMBS,
    OFF_FLAMES,
    OFF_ITEMS,
    OFF_NBOMBS,
    OFF_STEP,
    RIGID,
    WOOD,
    N,
)

COLORS = {
    "passage": (236, 236, 228),
    "rigid": (70, 70, 78),
    "wood": (150, 105, 60),
    "flames": (250, 140, 30),
    EXTRA_BOMB: (90, 200, 90),
    INCR_RANGE: (230, 200, 40),
    KICK: (170, 100, 220),
    "agent0": (40, 90, 220),
    "agent1": (220, 50, 50),
    "bomb": (20, 20, 20),
    "text": (255, 255, 255),
    "bar": (30, 30, 36),
}
_LETTER = {EXTRA_BOMB: "a", INCR_RANGE: "r", KICK: "k"}
_ARROW = {1: "^", 2: "v", 3: "<", 4: ">"}


def render_rgb(s: np.ndarray, cell: int = 32) -> np.ndarray:
    """An ``[8*cell + bar, 8*cell, 3]`` uint8 picture of state ``s``."""
    from PIL import Image, ImageDraw, ImageFont

    s = np.asarray(s)
    bar = cell
    img = Image.new("RGB", (N * cell, N * cell + bar), COLORS["bar"])
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default()
    bombs = {}
    for k in range(int(s[OFF_NBOMBS])):
        o = OFF_BOMBS + k * BOMB_FIELDS
        bombs[int(s[o + B_ROW]) * N + int(s[o + B_COL])] = (int(s[o + B_LIFE]), int(s[o + B_DIR]))
    for p in range(NCELLS):
        r, c = divmod(p, N)
        x0, y0, x1, y1 = c * cell, r * cell, (c + 1) * cell - 1, (r + 1) * cell - 1
        cx, cy = x0 + cell // 2, y0 + cell // 2
        v = int(s[OFF_BOARD + p])
        base = {RIGID: "rigid", WOOD: "wood", FLAMES: "flames"}.get(v, "passage")
        draw.rectangle([x0, y0, x1, y1], fill=COLORS[base], outline=(200, 200, 190))
        if v == WOOD and s[OFF_ITEMS + p]:
            draw.rectangle([x1 - cell // 4, y0 + 2, x1 - 2, y0 + cell // 4], fill=COLORS[int(s[OFF_ITEMS + p])])
        if v in _LETTER:
            draw.rectangle([x0 + 4, y0 + 4, x1 - 4, y1 - 4], fill=COLORS[v])
            draw.text((cx - 3, cy - 6), _LETTER[v], fill=(0, 0, 0), font=font)
        if v == FLAMES:
            lives = [life for life in range(3) if s[OFF_FLAMES + 3 * p + life]]
            shown = max(lives) + 1 if lives else 0  # the observation's flame_life (newest flame)
            draw.text((cx - 3, cy - 6), str(shown), fill=(120, 20, 0), font=font)
        if p in bombs:
            life, d = bombs[p]
            rad = cell // 2 - 5
            draw.ellipse([cx - rad, cy - rad, cx + rad, cy + rad], fill=COLORS["bomb"])
            draw.text((cx - 3, cy - 6), str(life) + (_ARROW.get(d, "")), fill=COLORS["text"], font=font)
    status = [f"step {int(s[OFF_STEP])}"]
    for i in range(2):
        o = OFF_AGENTS + i * AGENT_FIELDS
        r, c = int(s[o + A_ROW]), int(s[o + A_COL])
        x0, y0 = c * cell, r * cell
        rad = cell // 2 - 3
        cx, cy = x0 + cell // 2, y0 + cell // 2
        color = COLORS[f"agent{i}"]
        if s[o + A_ALIVE]:
            on_bomb = (r * N + c) in bombs
            draw.ellipse(
                [cx - rad, cy - rad, cx + rad, cy + rad],
                fill=color,
                outline=(0, 0, 0) if on_bomb else None,
                width=3 if on_bomb else 1,
            )
            draw.text((cx - 3, cy - 6), str(i), fill=COLORS["text"], font=font)
        else:
            draw.line([x0 + 4, y0 + 4, x0 + cell - 4, y0 + cell - 4], fill=color, width=3)
            draw.line([x0 + cell - 4, y0 + 4, x0 + 4, y0 + cell - 4], fill=color, width=3)
        status.append(f"{i}: ammo {int(s[o + A_AMMO])} bl {int(s[o + A_BLAST])}{' kick' if s[o + A_KICK] else ''}")
    draw.text((4, N * cell + 4), "  ".join(status[:2]), fill=COLORS["text"], font=font)
    draw.text((4, N * cell + 4 + cell // 2 - 2), status[2], fill=COLORS["text"], font=font)
    return np.asarray(img, dtype=np.uint8)


def save_gif(frames: list[np.ndarray], path: str, fps: float = 4.0) -> None:
    """Write RGB frames as an animated GIF (the last frame is held for a second)."""
    from PIL import Image

    if not frames:
        raise ValueError("save_gif: no frames")
    ims = [Image.fromarray(f) for f in frames]
    dur = [int(1000 / fps)] * (len(ims) - 1) + [1000]
    ims[0].save(path, save_all=True, append_images=ims[1:], duration=dur, loop=0, optimize=False)
