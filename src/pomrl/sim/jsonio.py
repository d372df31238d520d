"""State JSON in and out: the trace ``State`` format (docs/reference/traces.md) and the reference's ``get_json_info``
format (every value a JSON-encoded string, rules.md §8).

Everything is validated in Python before it reaches compiled code: a malformed state raises ``ValueError`` whose
message starts with the offending field (``bombs[2].position``, ``board[3][4]``, ...).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from .constants import (
    A_ALIVE,
    A_AMMO,
    A_BLAST,
    A_COL,
    A_KICK,
    A_ROW,
    AGENT_FIELDS,
    B_BLAST,
    B_COL,
    B_DIR,
    B_LIFE,
    B_OWNER,
    B_ROW,
    BOMB_FIELDS,
    FLAME_LIVES,
    MAX_BOMBS,
    NCELLS,
    NUM_AGENTS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_BOMBS,
    OFF_FLAMES,
    OFF_ITEMS,
    OFF_NBOMBS,
    OFF_NFLAMES,
    OFF_STEP,
    POWERUPS,
    STATE_SIZE,
    VALID_BOARD_CODES,
    N,
)

_FIELDS = ("step_count", "board", "agents", "bombs", "flames", "items")


def _int(v: Any, field: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int | np.integer):
        raise ValueError(f"{field}: expected an integer, got {type(v).__name__} {v!r}")
    if not lo <= int(v) <= hi:
        raise ValueError(f"{field}: {v} is out of range [{lo}, {hi}]")
    return int(v)


def _bool(v: Any, field: str) -> bool:
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, int) and v in (0, 1):
        return bool(v)
    raise ValueError(f"{field}: expected a boolean, got {type(v).__name__} {v!r}")


def _pos(v: Any, field: str) -> int:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise ValueError(f"{field}: expected a [row, col] pair, got {v!r}")
    r = _int(v[0], f"{field}[0]", 0, N - 1)
    c = _int(v[1], f"{field}[1]", 0, N - 1)
    return r * N + c


def _dict(v: Any, field: str, keys: tuple[str, ...]) -> dict:
    if not isinstance(v, dict):
        raise ValueError(f"{field or 'state'}: expected an object, got {type(v).__name__}")
    for k in keys:
        if k not in v:
            raise ValueError(f"{field + '.' if field else ''}{k}: missing field")
    return v


def _list(v: Any, field: str) -> list:
    if not isinstance(v, list | tuple):
        raise ValueError(f"{field}: expected a list, got {type(v).__name__}")
    return list(v)


def state_from_json(d: Any) -> np.ndarray:
    """Build a state vector from a trace-format ``State`` dict (fields already parsed)."""
    d = _dict(d, "", _FIELDS)
    s = np.zeros(STATE_SIZE, dtype=np.int16)
    s[OFF_STEP] = _int(d["step_count"], "step_count", 0, 10_000)
    board = _list(d["board"], "board")
    if len(board) != N:
        raise ValueError(f"board: expected {N} rows, got {len(board)}")
    for r, row in enumerate(board):
        row = _list(row, f"board[{r}]")
        if len(row) != N:
            raise ValueError(f"board[{r}]: expected {N} cells, got {len(row)}")
        for c, v in enumerate(row):
            v = _int(v, f"board[{r}][{c}]", 0, 255)
            if v not in VALID_BOARD_CODES:
                raise ValueError(f"board[{r}][{c}]: unknown cell code {v}")
            s[OFF_BOARD + r * N + c] = v
    agents = _list(d["agents"], "agents")
    if len(agents) != NUM_AGENTS:
        raise ValueError(f"agents: expected {NUM_AGENTS} agents, got {len(agents)}")
    for i, a in enumerate(agents):
        f = f"agents[{i}]"
        a = _dict(a, f, ("agent_id", "is_alive", "position", "ammo", "blast_strength", "can_kick"))
        if _int(a["agent_id"], f + ".agent_id", 0, NUM_AGENTS - 1) != i:
            raise ValueError(f"{f}.agent_id: agents must be listed in id order")
        o = OFF_AGENTS + i * AGENT_FIELDS
        p = _pos(a["position"], f + ".position")
        s[o + A_ALIVE] = _bool(a["is_alive"], f + ".is_alive")
        s[o + A_ROW], s[o + A_COL] = divmod(p, N)
        s[o + A_AMMO] = _int(a["ammo"], f + ".ammo", 0, 100)
        s[o + A_BLAST] = _int(a["blast_strength"], f + ".blast_strength", 1, 100)
        s[o + A_KICK] = _bool(a["can_kick"], f + ".can_kick")
    bombs = _list(d["bombs"], "bombs")
    if len(bombs) > MAX_BOMBS:
        raise ValueError(f"bombs: {len(bombs)} bombs exceed the capacity of {MAX_BOMBS}")
    s[OFF_NBOMBS] = len(bombs)
    for k, b in enumerate(bombs):
        f = f"bombs[{k}]"
        b = _dict(b, f, ("position", "bomber_id", "life", "blast_strength", "moving_direction"))
        o = OFF_BOMBS + k * BOMB_FIELDS
        s[o + B_ROW], s[o + B_COL] = divmod(_pos(b["position"], f + ".position"), N)
        s[o + B_OWNER] = _int(b["bomber_id"], f + ".bomber_id", 0, NUM_AGENTS - 1)
        s[o + B_LIFE] = _int(b["life"], f + ".life", 0, 100)
        s[o + B_BLAST] = _int(b["blast_strength"], f + ".blast_strength", 1, 100)
        md = b["moving_direction"]
        s[o + B_DIR] = 0 if md is None else _int(md, f + ".moving_direction", 1, 4)
    flames = _list(d["flames"], "flames")
    for j, fl in enumerate(flames):
        f = f"flames[{j}]"
        fl = _dict(fl, f, ("position", "life"))
        p = _pos(fl["position"], f + ".position")
        life = _int(fl["life"], f + ".life", 0, FLAME_LIVES - 1)
        s[OFF_FLAMES + 3 * p + life] += 1
    s[OFF_NFLAMES] = len(flames)
    items = _list(d["items"], "items")
    for j, it in enumerate(items):
        f = f"items[{j}]"
        it = _list(it, f)
        if len(it) != 2:
            raise ValueError(f"{f}: expected [[row, col], code], got {it!r}")
        p = _pos(it[0], f + "[0]")
        code = _int(it[1], f + "[1]", 0, 255)
        if code not in POWERUPS:
            raise ValueError(f"{f}[1]: {code} is not a power-up code (6, 7, 8)")
        if s[OFF_ITEMS + p] != 0:
            raise ValueError(f"{f}[0]: two items at the same position {list(divmod(p, N))}")
        s[OFF_ITEMS + p] = code
    return s


def state_to_json(s: np.ndarray) -> dict:
    """The trace-format ``State`` dict of a state vector (flames: older lives first, then row-major)."""
    s = np.asarray(s)
    board = s[OFF_BOARD : OFF_BOARD + NCELLS].reshape(N, N).astype(int).tolist()
    agents = []
    for i in range(NUM_AGENTS):
        o = OFF_AGENTS + i * AGENT_FIELDS
        agents.append(
            {
                "agent_id": i,
                "is_alive": bool(s[o + A_ALIVE]),
                "position": [int(s[o + A_ROW]), int(s[o + A_COL])],
                "ammo": int(s[o + A_AMMO]),
                "blast_strength": int(s[o + A_BLAST]),
                "can_kick": bool(s[o + A_KICK]),
            }
        )
    bombs = []
    for k in range(int(s[OFF_NBOMBS])):
        o = OFF_BOMBS + k * BOMB_FIELDS
        bombs.append(
            {
                "position": [int(s[o + B_ROW]), int(s[o + B_COL])],
                "bomber_id": int(s[o + B_OWNER]),
                "life": int(s[o + B_LIFE]),
                "blast_strength": int(s[o + B_BLAST]),
                "moving_direction": None if s[o + B_DIR] == 0 else int(s[o + B_DIR]),
            }
        )
    flames = []
    for life in range(FLAME_LIVES):
        for p in range(NCELLS):
            for _ in range(int(s[OFF_FLAMES + 3 * p + life])):
                flames.append({"position": [p // N, p % N], "life": life})
    items = [[[p // N, p % N], int(s[OFF_ITEMS + p])] for p in range(NCELLS) if s[OFF_ITEMS + p] != 0]
    return {
        "step_count": int(s[OFF_STEP]),
        "board": board,
        "agents": agents,
        "bombs": bombs,
        "flames": flames,
        "items": items,
    }


def state_from_reference_json(d: Any) -> np.ndarray:
    """Build a state from the reference's ``get_json_info()`` dict (string-encoded values; ints accepted too)."""
    if not isinstance(d, dict):
        raise ValueError(f"state: expected an object, got {type(d).__name__}")
    parsed = {}
    for k in _FIELDS:
        if k not in d:
            raise ValueError(f"{k}: missing field")
        v = d[k]
        if isinstance(v, str):
            try:
                v = json.loads(v)
            except json.JSONDecodeError as e:
                raise ValueError(f"{k}: not valid JSON ({e.msg})") from None
        parsed[k] = v
    if "board_size" in d:
        bs = d["board_size"]
        try:
            bs = json.loads(bs) if isinstance(bs, str) else bs
        except json.JSONDecodeError:
            raise ValueError("board_size: not valid JSON") from None
        if bs != N:
            raise ValueError(f"board_size: only {N} is supported, got {bs!r}")
    return state_from_json(parsed)


def state_to_reference_json(s: np.ndarray, intended_actions: list[int] | None = None) -> dict:
    """The reference's ``get_json_info()`` form: every value JSON-encoded as a string."""
    d = state_to_json(s)
    out = {"board_size": json.dumps(N)}
    for k in _FIELDS:
        out[k] = json.dumps(d[k])
    out["intended_actions"] = json.dumps(list(intended_actions or []))
    return out


def canonical(d: dict) -> dict:
    """A trace State normalised for comparison (docs/reference/traces.md): flames as a sorted multiset, items as a
    map."""
    return {
        "step_count": d["step_count"],
        "board": d["board"],
        "agents": d["agents"],
        "bombs": d["bombs"],
        "flames": sorted((tuple(f["position"]), f["life"]) for f in d["flames"]),
        "items": {tuple(p): c for p, c in d["items"]},
    }
