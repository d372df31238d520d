"""ASCII boards: ``render(state)`` draws a state as text and ``parse(text)`` reads a drawn board back.

The format is meant for humans (the terminal view of ``pomrl.play``) and for tests written as small drawn
positions. A board is 8 rows of 8 cell symbols (spaces between symbols are optional), followed by optional
annotation lines::

    . . # + . . . .        .  Passage        #  Rigid          +  Wood
    . 0 b . . . . .        0  agent 0        1  agent 1        b  bomb (a cell showing a bomb)
    . . . . . . . .        f  flames         a  ExtraBomb      r  IncrRange      k  Kick  (power-ups in the open)
    . . . . A . . .        A / R / K  wood hiding an ExtraBomb / IncrRange / Kick
    ...
    step 12                                   step_count (default 0)
    agent0 ammo=1 blast=2 kick=0 alive=1 pos=1,1   agent stats (defaults: ammo 1, blast 2, no kick, alive;
                                                   pos defaults to the cell drawn as 0 / 1)
    bomb 1,2 owner=0 life=9 blast=2 dir=right      a bomb, in list order (dir: none|up|down|left|right)
    flame 3,3 life=1                               a flame object (cells drawn as f get one of life 2)
    item 4,4 kick                                  a hidden power-up (also implied by A / R / K)

A ``b`` without a ``bomb`` line gets a default bomb (owner 0, life 9, blast 2, still) appended in row-major order.
``render`` writes every agent, bomb, flame and hidden item explicitly, so ``parse(render(s))`` reproduces ``s``
exactly. Lines starting with ``legend`` or ``;`` are ignored.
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
    ACTION_NAMES,
    AGENT0,
    AGENT1,
    AGENT_FIELDS,
    B_BLAST,
    B_COL,
    B_DIR,
    B_LIFE,
    B_OWNER,
    B_ROW,
    BOMB,
    BOMB_FIELDS,
    EXTRA_BOMB,
    FLAME_LIVES,
    FLAMES,
    INCR_RANGE,
    KICK,
    MAX_BOMBS,
    NCELLS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_BOMBS,
    OFF_FLAMES,
    OFF_ITEMS,
    OFF_NBOMBS,
    OFF_NFLAMES,
    OFF_STEP,
    PASSAGE,
    RIGID,
    STATE_SIZE,
    WOOD,
    N,
)

_SYM = {
    PASSAGE: ".",
    RIGID: "#",
    WOOD: "+",
    BOMB: "b",
    FLAMES: "f",
    EXTRA_BOMB: "a",
    INCR_RANGE: "r",
    KICK: "k",
    AGENT0: "0",
    AGENT1: "1",
}
_HIDDEN_SYM = {EXTRA_BOMB: "A", INCR_RANGE: "R", KICK: "K"}
_PARSE = {v: k for k, v in _SYM.items()}
_ITEM_NAMES = {
    "extra_bomb": EXTRA_BOMB,
    "ammo": EXTRA_BOMB,
    "incr_range": INCR_RANGE,
    "range": INCR_RANGE,
    "kick": KICK,
}
_ITEM_WORD = {EXTRA_BOMB: "extra_bomb", INCR_RANGE: "incr_range", KICK: "kick"}
_DIRS = {"none": 0, "up": 1, "down": 2, "left": 3, "right": 4}
_DIR_WORD = {v: k for k, v in _DIRS.items()}

LEGEND = (
    "legend: . passage  # rigid  + wood  A/R/K wood hiding extra-bomb/range/kick  a/r/k power-ups  "
    "b bomb  f flames  0/1 agents"
)


def render(s: np.ndarray, legend: bool = False, actions: tuple[int, int] | None = None) -> str:
    """The ASCII drawing of state ``s`` (see the module docstring); ``parse(render(s))`` equals ``s``."""
    s = np.asarray(s)
    lines = []
    for r in range(N):
        row = []
        for c in range(N):
            v = int(s[OFF_BOARD + r * N + c])
            hidden = int(s[OFF_ITEMS + r * N + c])
            row.append(_HIDDEN_SYM[hidden] if v == WOOD and hidden else _SYM.get(v, "?"))
        lines.append(" ".join(row))
    lines.append(f"step {int(s[OFF_STEP])}")
    for i in range(2):
        o = OFF_AGENTS + i * AGENT_FIELDS
        lines.append(
            f"agent{i} ammo={int(s[o + A_AMMO])} blast={int(s[o + A_BLAST])} kick={int(s[o + A_KICK])} "
            f"alive={int(s[o + A_ALIVE])} pos={int(s[o + A_ROW])},{int(s[o + A_COL])}"
        )
    for k in range(int(s[OFF_NBOMBS])):
        o = OFF_BOMBS + k * BOMB_FIELDS
        lines.append(
            f"bomb {int(s[o + B_ROW])},{int(s[o + B_COL])} owner={int(s[o + B_OWNER])} life={int(s[o + B_LIFE])} "
            f"blast={int(s[o + B_BLAST])} dir={_DIR_WORD[int(s[o + B_DIR])]}"
        )
    for p in range(NCELLS):
        for life in range(FLAME_LIVES):
            for _ in range(int(s[OFF_FLAMES + 3 * p + life])):
                lines.append(f"flame {p // N},{p % N} life={life}")
    for p in range(NCELLS):
        if s[OFF_ITEMS + p]:
            lines.append(f"item {p // N},{p % N} {_ITEM_WORD[int(s[OFF_ITEMS + p])]}")
    if actions is not None:
        lines.append(f"; last actions: agent0 {ACTION_NAMES[actions[0]]}, agent1 {ACTION_NAMES[actions[1]]}")
    if legend:
        lines.append(LEGEND)
    return "\n".join(lines)


def _rc(tok: str, where: str) -> tuple[int, int]:
    try:
        r, c = (int(x) for x in tok.split(","))
    except ValueError:
        raise ValueError(f"{where}: expected a position 'row,col', got {tok!r}") from None
    if not (0 <= r < N and 0 <= c < N):
        raise ValueError(f"{where}: position {r},{c} is off the board")
    return r, c


def _kv(toks: list[str], where: str) -> dict[str, str]:
    out = {}
    for t in toks:
        if "=" not in t:
            raise ValueError(f"{where}: expected key=value, got {t!r}")
        k, v = t.split("=", 1)
        out[k] = v
    return out


def _int(v: str, where: str) -> int:
    try:
        return int(v)
    except ValueError:
        raise ValueError(f"{where}: expected an integer, got {v!r}") from None


def parse(text: str) -> np.ndarray:
    """Read a drawn board (module docstring) into a state vector; ValueError naming the line on bad input."""
    s = np.zeros(STATE_SIZE, dtype=np.int16)
    raw = [ln.strip() for ln in text.strip("\n").splitlines()]
    raw = [ln for ln in raw if ln and not ln.startswith(";") and not ln.startswith("legend")]
    grid = [ln.replace(" ", "") for ln in raw[:N]]
    if len(grid) < N or any(len(g) != N for g in grid):
        raise ValueError(f"board: expected {N} rows of {N} cells, got rows of lengths {[len(g) for g in grid]}")
    agents_pos: dict[int, int] = {}
    default_bombs = []
    default_flames = []
    for r, g in enumerate(grid):
        for c, ch in enumerate(g):
            p = r * N + c
            if ch in _PARSE:
                v = _PARSE[ch]
            elif ch in "ARK":
                v = WOOD
                s[OFF_ITEMS + p] = {"A": EXTRA_BOMB, "R": INCR_RANGE, "K": KICK}[ch]
            else:
                raise ValueError(f"board[{r}][{c}]: unknown symbol {ch!r}")
            s[OFF_BOARD + p] = v
            if v in (AGENT0, AGENT1):
                agents_pos[v - AGENT0] = p
            elif v == BOMB:
                default_bombs.append(p)
            elif v == FLAMES:
                default_flames.append(p)
    stats = {i: {"ammo": 1, "blast": 2, "kick": 0, "alive": 1} for i in range(2)}
    bombs = []
    flames = []
    for n, ln in enumerate(raw[N:]):
        where = f"line {N + n + 1} ({ln!r})"
        toks = ln.split()
        head = toks[0]
        if head == "step":
            s[OFF_STEP] = _int(toks[1] if len(toks) > 1 else "", where)
        elif head in ("agent0", "agent1"):
            i = int(head[-1])
            kv = _kv(toks[1:], where)
            for key, val in kv.items():
                if key == "pos":
                    r, c = _rc(val, where)
                    agents_pos[i] = r * N + c
                elif key in stats[i]:
                    stats[i][key] = _int(val, where)
                else:
                    raise ValueError(f"{where}: unknown agent field {key!r}")
        elif head == "bomb":
            if len(toks) < 2:
                raise ValueError(f"{where}: expected 'bomb row,col ...'")
            r, c = _rc(toks[1], where)
            kv = _kv(toks[2:], where)
            d = kv.get("dir", "none")
            if d not in _DIRS:
                raise ValueError(f"{where}: unknown direction {d!r}")
            bombs.append(
                (
                    r * N + c,
                    _int(kv.get("owner", "0"), where),
                    _int(kv.get("life", "9"), where),
                    _int(kv.get("blast", "2"), where),
                    _DIRS[d],
                )
            )
        elif head == "flame":
            if len(toks) < 2:
                raise ValueError(f"{where}: expected 'flame row,col life=L'")
            r, c = _rc(toks[1], where)
            life = _int(_kv(toks[2:], where).get("life", "2"), where)
            if not 0 <= life < FLAME_LIVES:
                raise ValueError(f"{where}: flame life must be 0..2")
            flames.append((r * N + c, life))
        elif head == "item":
            if len(toks) != 3 or toks[2] not in _ITEM_NAMES:
                raise ValueError(f"{where}: expected 'item row,col extra_bomb|incr_range|kick'")
            r, c = _rc(toks[1], where)
            s[OFF_ITEMS + r * N + c] = _ITEM_NAMES[toks[2]]
        else:
            raise ValueError(f"{where}: unknown annotation {head!r}")
    explicit = {b[0] for b in bombs}
    bombs += [(p, 0, 9, 2, 0) for p in default_bombs if p not in explicit]
    if len(bombs) > MAX_BOMBS:
        raise ValueError(f"bombs: {len(bombs)} bombs exceed the capacity of {MAX_BOMBS}")
    explicit_f = {f[0] for f in flames}
    flames += [(p, 2) for p in default_flames if p not in explicit_f]
    for i in range(2):
        if i not in agents_pos:
            raise ValueError(f"agent{i}: no position (draw {i} on the board or give pos=row,col)")
        o = OFF_AGENTS + i * AGENT_FIELDS
        s[o + A_ROW], s[o + A_COL] = divmod(agents_pos[i], N)
        s[o + A_AMMO] = stats[i]["ammo"]
        s[o + A_BLAST] = stats[i]["blast"]
        s[o + A_KICK] = stats[i]["kick"]
        s[o + A_ALIVE] = stats[i]["alive"]
    s[OFF_NBOMBS] = len(bombs)
    for k, (p, owner, life, blast, d) in enumerate(bombs):
        o = OFF_BOMBS + k * BOMB_FIELDS
        s[o + B_ROW], s[o + B_COL] = divmod(p, N)
        s[o + B_OWNER], s[o + B_LIFE], s[o + B_BLAST], s[o + B_DIR] = owner, life, blast, d
    for p, life in flames:
        s[OFF_FLAMES + 3 * p + life] += 1
    s[OFF_NFLAMES] = len(flames)
    return s
