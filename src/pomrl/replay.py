"""Replays: games saved in the reference trace format (docs/reference/traces.md), so that
``python -m pomrl.sim.conformance FILE`` replays them through the simulator.

A replay file is JSON Lines (``.jsonl``, or gzip-compressed ``.jsonl.gz``), one episode per line::

    {"agents": ["mcts", "simple"], "config": "OneVsOne-v0", "max_steps": 800,
     "init": State, "steps": [{"a": [a0, a1], "s": State, "r": [r0, r1], "done": bool,
                               "result": "Incomplete" | "Win" | "Tie", "winners": [id] (only on a Win)}, ...],
     "length": T, "final_reward": [r0, r1], "result": ..., "winners": [...],
     "pomrl": {"start_mode", "tie_mode", "paper_final_reward", "seat", "agent", "opp", "seed", "game", ...}}

The rewards ``r`` / ``final_reward`` follow the reference tie rule (a double death before step 800 gives 0, 0), so
the file stays a valid reference trace whatever mode the game was played in; ``pomrl.paper_final_reward`` holds
the paper's rewards (every tie -1, -1) and ``pomrl.start_mode`` / ``pomrl.tie_mode`` the modes of the game. A game
cut short (``max_steps`` below the rules' 800) ends with ``result`` ``"Incomplete"`` and no ``done``.

:func:`record_episode` builds a record, :func:`save_replays` writes records, :func:`load_replay` reads and
validates a file (``ValueError`` naming the episode and the field, e.g. ``steps[3].a``).
"""

from __future__ import annotations

import gzip
import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .sim.constants import NUM_ACTIONS, RESULT_NAMES, RESULT_WIN, STATE_SIZE, TIE_PAPER, TIE_REFERENCE
from .sim.core import is_done, new_workspace, result, reward, step_ws
from .sim.jsonio import canonical, state_from_json, state_to_json

CONFIG = "OneVsOne-v0"
MAX_STEPS = 800


def _outcome(s: np.ndarray) -> tuple[list[int], bool, str, list[int]]:
    """Reference rewards, done, result name and winners of the step that produced ``s``."""
    code, winner = result(s)
    r = [int(reward(s, 0, TIE_REFERENCE)), int(reward(s, 1, TIE_REFERENCE))]
    return r, bool(is_done(s)), RESULT_NAMES[code], [int(winner)] if code == RESULT_WIN else []


def record_episode(
    init: np.ndarray,
    actions: Sequence[Sequence[int]],
    states: Sequence[np.ndarray],
    agents: Sequence[str],
    start_mode: str = "reference",
    tie_mode: str = "reference",
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The trace-format record of one game: ``init`` (the state after reset), the joint ``actions`` of each step
    and the ``states`` after each step (same length). ``agents`` names the policies of agent 0 and agent 1;
    ``extra`` is merged into the ``pomrl`` field (seat, seed, ...)."""
    if len(actions) != len(states):
        raise ValueError(f"record_episode: {len(actions)} actions but {len(states)} states")
    if len(agents) != 2:
        raise ValueError(f"record_episode: agents must name 2 policies, got {list(agents)!r}")
    steps = []
    for a, s in zip(actions, states, strict=True):
        r, done, res, winners = _outcome(s)
        step = {"a": [int(a[0]), int(a[1])], "s": state_to_json(s), "r": r, "done": done, "result": res}
        if winners:
            step["winners"] = winners
        steps.append(step)
    last = states[-1] if len(states) else init
    r, _, res, winners = _outcome(last) if len(states) else ([0, 0], False, "Incomplete", [])
    paper = [int(reward(last, 0, TIE_PAPER)), int(reward(last, 1, TIE_PAPER))] if len(states) else [0, 0]
    pomrl = {"start_mode": str(start_mode), "tie_mode": str(tie_mode), "paper_final_reward": paper}
    pomrl.update(extra or {})
    return {
        "agents": [str(a) for a in agents],
        "config": CONFIG,
        "max_steps": MAX_STEPS,
        "init": state_to_json(init),
        "steps": steps,
        "length": len(steps),
        "final_reward": r,
        "result": res,
        "winners": winners,
        "pomrl": pomrl,
    }


def _open(path: str | os.PathLike, mode: str):
    return gzip.open(path, mode) if str(path).endswith(".gz") else open(path, mode)


def save_replays(path: str | os.PathLike, episodes: Iterable[dict[str, Any]]) -> Path:
    """Write episode records to ``path`` (``.jsonl`` or ``.jsonl.gz``), one per line; returns the path."""
    path = Path(path)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    with _open(path, "wt") as f:
        for ep in episodes:
            f.write(json.dumps(ep, separators=(",", ":")) + "\n")
    return path


# ----------------------------------------------------------------------------------------------- validation


def _int(v: Any, field: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ValueError(f"{field}: expected an integer in [{lo}, {hi}], got {v!r}")
    return v


def _pair(v: Any, field: str, lo: int, hi: int) -> list[int]:
    if not isinstance(v, list) or len(v) != 2:
        raise ValueError(f"{field}: expected a list of 2 integers, got {v!r}")
    return [_int(x, f"{field}[{i}]", lo, hi) for i, x in enumerate(v)]


def _winners(v: Any, field: str) -> list[int]:
    if not isinstance(v, list) or len(v) > 1:
        raise ValueError(f"{field}: expected [] or [agent id], got {v!r}")
    return [_int(x, f"{field}[0]", 0, 1) for x in v]


def _state(v: Any, field: str) -> np.ndarray:
    try:
        return state_from_json(v)
    except ValueError as e:
        raise ValueError(f"{field}.{e}" if isinstance(v, dict) else f"{field}: {e}") from None
    except (TypeError, OverflowError) as e:  # defensive: a value state_from_json did not anticipate
        raise ValueError(f"{field}: invalid state ({e})") from None


def _differences(got: dict, want: dict) -> list[str]:
    cg, cw = canonical(got), canonical(want)
    return [k for k in cg if cg[k] != cw[k]]


def validate_episode(ep: Any, verify: bool = True) -> dict[str, Any]:
    """Check one episode record and convert it: returns ``{"states": int16 [T+1, STATE_SIZE]`` (init, then the
    state after each step), ``"actions": int64 [T, 2]``, ``"rewards": int64 [T, 2]`` (reference tie rule),
    ``"record": ep}``. With ``verify`` every step must be what the simulator makes of the previous state and the
    step's actions (state, rewards, done, result, winners). ``ValueError`` names the offending field."""
    if not isinstance(ep, dict):
        raise ValueError(f"episode: expected an object, got {type(ep).__name__}")
    for key in ("init", "steps"):
        if key not in ep:
            raise ValueError(f"{key}: missing field")
    init = _state(ep["init"], "init")
    steps = ep["steps"]
    if not isinstance(steps, list):
        raise ValueError(f"steps: expected a list, got {type(steps).__name__}")
    t_len = len(steps)
    states = np.zeros((t_len + 1, STATE_SIZE), dtype=np.int16)
    states[0] = init
    actions = np.zeros((t_len, 2), dtype=np.int64)
    rewards = np.zeros((t_len, 2), dtype=np.int64)
    sim, ws = init.copy(), new_workspace()
    for t, st in enumerate(steps):
        f = f"steps[{t}]"
        if not isinstance(st, dict):
            raise ValueError(f"{f}: expected an object, got {type(st).__name__}")
        for key in ("a", "s", "r", "done", "result"):
            if key not in st:
                raise ValueError(f"{f}.{key}: missing field")
        actions[t] = _pair(st["a"], f + ".a", 0, NUM_ACTIONS - 1)
        states[t + 1] = _state(st["s"], f + ".s")
        rewards[t] = _pair(st["r"], f + ".r", -1, 1)
        if not isinstance(st["done"], bool):
            raise ValueError(f"{f}.done: expected a boolean, got {st['done']!r}")
        if st["result"] not in RESULT_NAMES:
            raise ValueError(f"{f}.result: expected one of {list(RESULT_NAMES)}, got {st['result']!r}")
        if (st["result"] == "Win") != ("winners" in st):
            raise ValueError(f"{f}.winners: present exactly when result is 'Win' (result {st['result']!r})")
        if "winners" in st and len(_winners(st["winners"], f + ".winners")) != 1:
            raise ValueError(f"{f}.winners: a win has exactly one winner, got {st['winners']!r}")
        if st["done"] != (st["result"] != "Incomplete"):
            raise ValueError(f"{f}.done: {st['done']} does not agree with result {st['result']!r}")
        if t + 1 < t_len and st["done"]:
            raise ValueError(f"steps[{t + 1}]: the game was already over at {f}")
        if verify:
            try:
                step_ws(sim, int(actions[t, 0]), int(actions[t, 1]), ws)
            except OverflowError as e:  # a loaded state whose bombs exceed the capacity
                raise ValueError(f"{f}.a: the simulator cannot play this step ({e})") from None
            diff = _differences(state_to_json(sim), state_to_json(states[t + 1]))
            if diff:
                raise ValueError(
                    f"{f}.s: not the simulator's next state after {f}.a={actions[t].tolist()} "
                    f"(differs in {', '.join(diff)})"
                )
            r, done, res, winners = _outcome(sim)
            if r != rewards[t].tolist():
                raise ValueError(f"{f}.r: {rewards[t].tolist()}, the simulator gives {r} (reference tie rule)")
            if done != st["done"] or res != st["result"] or winners != st.get("winners", []):
                raise ValueError(f"{f}.result: {st['result']!r}, the simulator gives {res!r} winners {winners}")
    _check_summary(ep, t_len, steps)
    return {"states": states, "actions": actions, "rewards": rewards, "record": ep}


def _check_summary(ep: dict, t_len: int, steps: list) -> None:
    """The optional per-episode fields: types, and agreement with the steps they copy."""
    if "length" in ep and _int(ep["length"], "length", 0, 10**6) != t_len:
        raise ValueError(f"length: {ep['length']} but there are {t_len} steps")
    last = steps[-1] if steps else None
    if "final_reward" in ep:
        fr = _pair(ep["final_reward"], "final_reward", -1, 1)
        if last is not None and fr != last["r"]:
            raise ValueError(f"final_reward: {fr} is not the last step's r {last['r']}")
    if "result" in ep:
        if ep["result"] not in RESULT_NAMES:
            raise ValueError(f"result: expected one of {list(RESULT_NAMES)}, got {ep['result']!r}")
        if last is not None and ep["result"] != last["result"]:
            raise ValueError(f"result: {ep['result']!r} is not the last step's result {last['result']!r}")
    if "winners" in ep:
        w = _winners(ep["winners"], "winners")
        if last is not None and w != last.get("winners", []):
            raise ValueError(f"winners: {w} is not the last step's winners {last.get('winners', [])}")
    if "agents" in ep:
        a = ep["agents"]
        if not isinstance(a, list) or len(a) != 2 or not all(isinstance(x, str) for x in a):
            raise ValueError(f"agents: expected the names of 2 policies, got {a!r}")
    if "max_steps" in ep:
        _int(ep["max_steps"], "max_steps", 1, 10**6)
    if "pomrl" in ep:
        p = ep["pomrl"]
        if not isinstance(p, dict):
            raise ValueError(f"pomrl: expected an object, got {type(p).__name__}")
        if "paper_final_reward" in p:
            _pair(p["paper_final_reward"], "pomrl.paper_final_reward", -1, 1)
        for key, options in (("start_mode", ("reference", "random_corners")), ("tie_mode", ("reference", "paper"))):
            if key in p and p[key] not in options:
                raise ValueError(f"pomrl.{key}: expected one of {list(options)}, got {p[key]!r}")
        if "seat" in p:
            _int(p["seat"], "pomrl.seat", 0, 1)


def _no_constants(name: str) -> float:
    raise ValueError(f"{name} is not valid JSON")


def load_replay(path: str | os.PathLike, verify: bool = True) -> list[dict[str, Any]]:
    """Read and validate a replay file; returns one :func:`validate_episode` dict per episode.

    ``ValueError`` (one line) for a missing or unreadable file, a line that is not JSON, or a malformed episode:
    ``replay PATH, episode E (line L): FIELD: what is wrong``."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"replay {path}: no such file")
    episodes = []
    try:
        with _open(path, "rt") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError, EOFError) as e:
        raise ValueError(f"replay {path}: unreadable ({type(e).__name__}: {e})") from None
    for n, line in enumerate(lines):
        if not line.strip():
            continue
        where = f"replay {path}, episode {len(episodes)} (line {n + 1})"
        try:
            ep = json.loads(line, parse_constant=_no_constants)
        except json.JSONDecodeError as e:
            raise ValueError(f"{where}: not valid JSON ({e.msg})") from None
        except (ValueError, RecursionError) as e:
            raise ValueError(f"{where}: not valid JSON ({e})") from None
        try:
            episodes.append(validate_episode(ep, verify=verify))
        except ValueError as e:
            raise ValueError(f"{where}: {e}") from None
    if not episodes:
        raise ValueError(f"replay {path}: no episodes")
    return episodes
