"""Replay recorded SimpleAgent decisions and report how many the compiled SimpleAgent reproduces.

Usage: ``python -m pomrl.agents.conformance FILE... [--own-rng SEED] [-v]`` (decision files, format in
docs/reference/traces.md "SimpleAgent decisions"). Each episode is replayed with the simulator from its ``init`` state
and recorded actions; at each decision ``(t, agent_id)`` the agent sees the state after step ``t``.

* Default (exact replay): the agent starts from the recorded ``memory_before`` and draws the recorded random
  values (``["random", v]`` -> v, ``["choice", n, idx]`` -> (idx + 0.5) / n). A decision matches iff the action,
  ``memory_after``, the kind and number of every draw (n of each choice, whole log consumed) all agree, and the
  recorded observation's board and position agree with the simulated state. Last line exactly
  ``simple-agent replay: M/N decisions match``; exit status 0 iff M == N.
* ``--own-rng SEED``: the agent draws from its own stream (``make_rng(SEED)``) and carries its own memory from
  its previous decision in the episode (fresh at the episode start). Last line
  ``simple-agent agreement: P%`` (the share of recorded actions reproduced; ~70% on the public file is what a
  correct agent gives, docs/reference/traces.md). With ``--recorded-memory`` each decision starts from the recorded
  ``memory_before`` instead (the way docs/reference/traces.md measured its 69.6-70.6% band). Exit status 0.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from pomrl.sim.conformance import read_episodes
from pomrl.sim.constants import A_COL, A_ROW, AGENT_FIELDS, NCELLS, OFF_AGENTS, OFF_BOARD, N
from pomrl.sim.core import new_workspace, step_ws
from pomrl.sim.jsonio import state_from_json
from pomrl.sim.rng import make_rng

from .draws import make_tape, tape_problems
from .memory import MEM_NRECENT, MEM_PREV_DIR, MEM_RECENT, MEMORY_SIZE, RECENT_LEN
from .policy import reset_memory
from .simple import simple_act


def memory_from_json(d: dict, mem: np.ndarray) -> None:
    """Load a recorded SimpleAgent memory (``recently_visited_positions``, ``prev_direction``) into ``mem``."""
    if not isinstance(d, dict) or "recently_visited_positions" not in d or "prev_direction" not in d:
        raise ValueError("memory: expected {'recently_visited_positions': [...], 'prev_direction': ...}")
    recent = d["recently_visited_positions"]
    if not isinstance(recent, list) or len(recent) > RECENT_LEN:
        raise ValueError(f"memory.recently_visited_positions: expected a list of at most {RECENT_LEN} positions")
    reset_memory(mem)
    for i, pos in enumerate(recent):
        r, c = int(pos[0]), int(pos[1])
        if not (0 <= r < N and 0 <= c < N):
            raise ValueError(f"memory.recently_visited_positions[{i}]: {pos} is off the board")
        mem[MEM_RECENT + i] = r * N + c
    mem[MEM_NRECENT] = len(recent)
    pd = d["prev_direction"]
    if pd is not None and int(pd) not in (1, 2, 3, 4):
        raise ValueError(f"memory.prev_direction: {pd!r} is not null or 1..4")
    mem[MEM_PREV_DIR] = 0 if pd is None else int(pd)


def memory_to_json(mem: np.ndarray) -> dict:
    """The persistent part of ``mem`` in the traces' memory format."""
    n = int(mem[MEM_NRECENT])
    recent = [[int(mem[MEM_RECENT + i]) // N, int(mem[MEM_RECENT + i]) % N] for i in range(n)]
    pd = int(mem[MEM_PREV_DIR])
    return {"recently_visited_positions": recent, "prev_direction": None if pd == 0 else pd}


def _obs_problems(s: np.ndarray, dec: dict) -> list[str]:
    obs = dec["obs"]
    out = []
    board = [int(v) for row in obs["board"] for v in row]
    if board != [int(v) for v in s[OFF_BOARD : OFF_BOARD + NCELLS]]:
        out.append("obs board differs from the simulated state")
    ao = OFF_AGENTS + int(dec["agent_id"]) * AGENT_FIELDS
    if [int(s[ao + A_ROW]), int(s[ao + A_COL])] != [int(v) for v in obs["position"]]:
        out.append("obs position differs from the simulated state")
    return out


def _decisions_by_step(ep: dict) -> dict[int, list[dict]]:
    by_t: dict[int, list[dict]] = {}
    for dec in ep.get("decisions", []):
        by_t.setdefault(int(dec["t"]), []).append(dec)
    return by_t


def replay_episode(
    ep: dict, own_rng: np.ndarray | None = None, recorded_memory: bool = False
) -> tuple[int, int, str | None]:
    """Replay the decisions of one episode; returns (matching, decisions, first mismatch or None).

    With ``own_rng`` (a ``uint64[1]`` stream) the agent draws from it and "matching" counts equal actions
    only; it carries its own memory from decision to decision, or, with ``recorded_memory``, starts each
    decision from the recorded ``memory_before`` (how docs/reference/traces.md's 69.6-70.6% band was measured).
    """
    s = state_from_json(ep["init"])
    ws = new_workspace()
    steps = ep.get("steps", [])
    by_t = _decisions_by_step(ep)
    if by_t and max(by_t) > len(steps):
        raise ValueError(f"decision at t={max(by_t)} but the episode has only {len(steps)} steps")
    mems = [np.zeros(MEMORY_SIZE, dtype=np.int16) for _ in range(2)]
    ok = total = 0
    first = None
    for t in range(len(steps) + 1):
        for dec in by_t.get(t, []):
            seat = int(dec["agent_id"])
            if seat not in (0, 1):
                raise ValueError(f"decision t={t}: agent_id {seat} is not 0 or 1")
            mem = mems[seat]
            total += 1
            if own_rng is not None:
                if recorded_memory:
                    memory_from_json(dec["memory_before"], mem)
                a = int(simple_act(s, seat, mem, own_rng))
                ok += a == int(dec["action"])
                continue
            memory_from_json(dec["memory_before"], mem)
            draws = dec["rng"]
            tape = make_tape(draws)
            a = int(simple_act(s, seat, mem, tape))
            problems = _obs_problems(s, dec)
            if a != int(dec["action"]):
                problems.append(f"action {a} != {dec['action']}")
            problems += tape_problems(tape, draws)
            got_mem = memory_to_json(mem)
            if got_mem != dec["memory_after"]:
                problems.append(f"memory_after {got_mem} != {dec['memory_after']}")
            if problems:
                if first is None:
                    first = f"t={t} agent {seat}: {'; '.join(problems)}"
            else:
                ok += 1
        if t < len(steps):
            a0, a1 = steps[t]["a"]
            step_ws(s, int(a0), int(a1), ws)
    return ok, total, first


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pomrl.agents.conformance", description=__doc__.split("\n")[0])
    p.add_argument("files", nargs="+", help="SimpleAgent decision files (.jsonl or .jsonl.gz)")
    p.add_argument("--own-rng", type=int, default=None, metavar="SEED", help="use an own random stream")
    p.add_argument(
        "--recorded-memory",
        action="store_true",
        help="with --own-rng: start each decision from the recorded memory instead of the agent's own",
    )
    p.add_argument("-v", "--verbose", action="store_true", help="print the first mismatch of each episode")
    args = p.parse_args(argv)
    rng = None if args.own_rng is None else make_rng(args.own_rng)
    total_ok = total = 0
    for path in args.files:
        f_ok = f_n = 0
        try:
            for e, ep in enumerate(read_episodes(path)):
                ok, n, first = replay_episode(ep, rng, args.recorded_memory)
                f_ok += ok
                f_n += n
                if first and args.verbose:
                    print(f"  {path} episode {ep.get('seed', e)}: {first}")
        except (OSError, ValueError, KeyError, TypeError, IndexError) as ex:
            print(f"{path}: error: {ex}")
            f_n += 1
        print(f"{path}: {f_ok}/{f_n} decisions {'agree' if rng is not None else 'match'}")
        total_ok += f_ok
        total += f_n
    if rng is not None:
        pct = 100.0 * total_ok / total if total else 0.0
        print(f"simple-agent agreement: {pct:.1f}%")
        return 0 if total > 0 else 1
    print(f"simple-agent replay: {total_ok}/{total} decisions match")
    return 0 if total_ok == total and total > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
