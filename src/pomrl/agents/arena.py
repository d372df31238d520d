"""Matches between two agents and their summaries: :func:`play_match` (any two :class:`Agent`, one game at a
time, from the agent's side), :func:`summarize` (the counts of ``eval.json``), :func:`last_line` (the
``eval: W/L/T = ...`` contract line). ``pomrl.evaluate`` is the command line over these; the batched checkpoint
evaluation (:mod:`pomrl.a3c.checkpoint_agent`) fills the same result arrays.

Seats alternate: the agent plays seat ``g % 2`` in game ``g``; game ``g`` draws its board from stream ``3g`` and the
two seats' agents streams ``3g + 1`` / ``3g + 2`` of ``make_rngs(seed, 3 * games)``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .registry import Agent

__all__ = ["play_match", "summarize", "last_line", "mean_ci95", "died_by_own_hand", "killed_by"]
__all__ += ["new_match_result", "record_game_end", "progress_line"]


def new_match_result(games: int) -> dict[str, np.ndarray]:
    """The per-game arrays of a :func:`play_match` result, zeroed (seats ``g % 2``)."""
    return {
        "outcome": np.zeros(games, dtype=np.int8),
        "timeout": np.zeros(games, dtype=np.bool_),
        "length": np.zeros(games, dtype=np.int64),
        "reward": np.zeros(games, dtype=np.float32),
        "seat": (np.arange(games) % 2).astype(np.int64),
        "agent_suicide": np.zeros(games, dtype=np.bool_),
        "opp_suicide": np.zeros(games, dtype=np.bool_),
        "agent_kill": np.zeros(games, dtype=np.bool_),
    }


def record_game_end(
    out: dict[str, np.ndarray], g: int, s: np.ndarray, prev: np.ndarray, a0: int, a1: int, seat: int, tie_mode: int
) -> None:
    """Write game ``g``'s entries of ``out`` from its final state ``s``, the state ``prev`` before the last step
    and that step's actions ``a0, a1``; the agent played ``seat``, ``tie_mode`` is the mode's id."""
    from ..sim.constants import A_ALIVE, AGENT_FIELDS, OFF_AGENTS, OFF_STEP
    from ..sim.core import reward

    me = s[OFF_AGENTS + seat * AGENT_FIELDS + A_ALIVE] != 0
    other = s[OFF_AGENTS + (1 - seat) * AGENT_FIELDS + A_ALIVE] != 0
    out["outcome"][g] = 1 if me and not other else (-1 if other and not me else 0)
    out["timeout"][g] = me and other
    out["length"][g] = s[OFF_STEP]
    out["reward"][g] = reward(s, seat, tie_mode)
    if not me:
        out["agent_suicide"][g] = died_by_own_hand(prev, a0, a1, seat)
    if not other:
        out["opp_suicide"][g] = died_by_own_hand(prev, a0, a1, 1 - seat)
        out["agent_kill"][g] = killed_by(prev, a0, a1, seat)


def play_match(
    agent: Agent,
    opp: Agent,
    games: int,
    seed: int,
    start_mode: str,
    tie_mode: str,
    log_every: int = 0,
    log: Callable[[str], None] | None = None,
) -> dict[str, np.ndarray]:
    """Play the games (see the module docstring). Returns arrays of length ``games`` from the agent's side:
    ``outcome`` (1 win, -1 loss, 0 tie), ``timeout`` (tie at step 800, both alive), ``length``, ``reward``
    (final reward under ``tie_mode``), ``seat``, ``agent_suicide`` / ``opp_suicide`` (that player died by its own
    hand, see :func:`died_by_own_hand`), ``agent_kill`` (the opponent died by the agent's bombs, see
    :func:`killed_by`); plus ``agent_time_s`` / ``agent_moves`` (float / int totals)."""
    from ..sim.constants import A_ALIVE, AGENT_FIELDS, OFF_AGENTS, start_mode_id, tie_mode_id
    from ..sim.core import is_done, new_state, new_workspace, step_ws
    from ..sim.generate import reset
    from ..sim.rng import make_rngs

    sm, tm = start_mode_id(start_mode), tie_mode_id(tie_mode)
    if int(games) < 1:
        raise ValueError(f"games: expected an integer >= 1, got {games!r}")
    rngs = make_rngs(seed, 3 * games)
    s, ws = new_state(), new_workspace()
    out = new_match_result(games)
    prev = new_state()
    agent_time, agent_moves = 0.0, 0
    for g in range(games):
        seat = g % 2
        reset(s, rngs[3 * g], sm)
        agent.reset(seat, rngs[3 * g + 1 + seat])
        opp.reset(1 - seat, rngs[3 * g + 2 - seat])
        players = (agent, opp) if seat == 0 else (opp, agent)
        while not is_done(s):
            acts = [0, 0]
            for p in (0, 1):
                if s[OFF_AGENTS + p * AGENT_FIELDS + A_ALIVE] != 0:
                    if p == seat:
                        t0 = time.perf_counter()
                        acts[p] = players[p].act(s)
                        agent_time += time.perf_counter() - t0
                        agent_moves += 1
                    else:
                        acts[p] = players[p].act(s)
            prev[:] = s
            step_ws(s, acts[0], acts[1], ws)
        record_game_end(out, g, s, prev, acts[0], acts[1], seat, tm)
        if log is not None and log_every and (g + 1) % log_every == 0:
            log(progress_line(out, g + 1, games, agent_time, agent_moves))
    out["agent_time_s"] = np.float64(agent_time)
    out["agent_moves"] = np.int64(agent_moves)
    return out


def progress_line(out: dict[str, np.ndarray], done: int, games: int, agent_time: float, agent_moves: int) -> str:
    """``[done/games] W/L/T = ..., mean reward ..., ms/move`` over the games finished so far (``out["length"] >
    0`` marks them: every game lasts at least one step)."""
    fin = out["length"] > 0
    o = out["outcome"][fin]
    return (
        f"[{done}/{games}] W/L/T = {(o == 1).sum()}/{(o == -1).sum()}/{(o == 0).sum()}, "
        f"mean reward {out['reward'][fin].mean():.3f}, {agent_time / max(agent_moves, 1) * 1e3:.2f} ms/move"
    )


def died_by_own_hand(prev: np.ndarray, a0: int, a1: int, seat: int) -> bool:
    """Would ``seat`` also die in the step ``prev -> (a0, a1)`` if the other player's bombs were not there?
    True: it was killed by its own bombs or walked into standing flames (a suicide). The env's rule
    (:func:`pomrl.envs.games.is_suicide`), so evaluation and training count suicides alike."""
    from ..envs.games import is_suicide
    from ..sim.core import new_state, new_workspace

    prev = np.ascontiguousarray(prev, dtype=np.int16)
    return bool(is_suicide(prev=prev, a0=int(a0), a1=int(a1), seat=int(seat), cf=new_state(), ws=new_workspace()))


def killed_by(prev: np.ndarray, a0: int, a1: int, seat: int) -> bool:
    """The other player died in the step ``prev -> (a0, a1)``: would it have survived without ``seat``'s bombs?
    (a kill by ``seat``). The env's rule (:func:`pomrl.envs.games.is_kill`, the mirror of the suicide rule)."""
    from ..envs.games import is_kill
    from ..sim.core import new_state, new_workspace

    prev = np.ascontiguousarray(prev, dtype=np.int16)
    return bool(is_kill(prev=prev, a0=int(a0), a1=int(a1), seat=int(seat), cf=new_state(), ws=new_workspace()))


def mean_ci95(x: np.ndarray) -> tuple[float, float, float]:
    """Mean and its normal-approximation 95% interval (mean +- 1.96 * sample std / sqrt(n))."""
    x = np.asarray(x, dtype=np.float64)
    m = float(x.mean())
    if x.size < 2:
        return m, m, m
    h = 1.96 * float(x.std(ddof=1)) / math.sqrt(x.size)
    return m, m - h, m + h


def summarize(res: dict[str, np.ndarray]) -> dict[str, Any]:
    """Counts (wins, losses, ties split into double deaths and timeouts, per seat; the agent's suicides and
    kills, also in double deaths), mean reward and its CI, mean length."""
    o, t, seat = res["outcome"], res["timeout"], res["seat"]
    m, lo, hi = mean_ci95(res["reward"])
    by_seat = {}
    for k in (0, 1):
        ok = o[seat == k]
        by_seat[str(k)] = {"games": int(ok.size), "W": int((ok == 1).sum()), "L": int((ok == -1).sum())}
        by_seat[str(k)]["T"] = int((ok == 0).sum())
    moves = int(res["agent_moves"])
    return {
        "games": int(o.size),
        "W": int((o == 1).sum()),
        "L": int((o == -1).sum()),
        "T": int((o == 0).sum()),
        "tie_double_death": int(((o == 0) & ~t).sum()),
        "tie_timeout": int(((o == 0) & t).sum()),
        "L_by_suicide": int(((o == -1) & res["agent_suicide"]).sum()),
        "W_by_opp_suicide": int(((o == 1) & res["opp_suicide"]).sum()),
        "suicides": int(res["agent_suicide"].sum()),
        "kills": int(res["agent_kill"].sum()),
        "W_by_kill": int(((o == 1) & res["agent_kill"]).sum()),
        "mean_reward": m,
        "ci95": [lo, hi],
        "mean_length": float(res["length"].mean()),
        "by_seat": by_seat,
        "agent_ms_per_move": float(res["agent_time_s"]) / max(moves, 1) * 1e3,
        "agent_moves": moves,
    }


def last_line(summary: dict[str, Any], prefix: str = "eval") -> str:
    """The contract's final line: ``eval: W/L/T = w/l/t, mean reward R (95% CI lo..hi)`` (another ``prefix``,
    e.g. ``eval (sample)``, for the lines before it)."""
    lo, hi = summary["ci95"]
    return (
        f"{prefix}: W/L/T = {summary['W']}/{summary['L']}/{summary['T']}, "
        f"mean reward {summary['mean_reward']:.3f} (95% CI {lo:.3f}..{hi:.3f})"
    )
