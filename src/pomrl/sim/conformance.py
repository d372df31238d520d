"""Replay reference trace files through the simulator and report how many transitions match.

Usage: ``python -m pomrl.sim.conformance FILE...`` (``.jsonl`` or ``.jsonl.gz``, one episode per line, format in
docs/reference/traces.md). One line per file, then the last line ``conformance: M/N transitions match``; exit
status 0 iff M == N. Comparison rules follow docs/reference/traces.md: step_count, board, agents and bombs (in
order) exact, flames as a sorted multiset, items as a map, and the rewards, done, result and winners of every step.
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from collections.abc import Iterator

from .constants import RESULT_NAMES, TIE_REFERENCE
from .core import is_done, new_workspace, result, reward, step_ws
from .jsonio import canonical, state_from_json, state_to_json


def read_episodes(path: str) -> Iterator[dict]:
    """Episodes of a trace file, one dict per JSON line."""
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        for n, line in enumerate(f):
            line = line.strip()
            if line:
                try:
                    yield json.loads(line)
                except json.JSONDecodeError as e:
                    raise ValueError(f"{path}:{n + 1}: not valid JSON ({e.msg})") from None


def replay_episode(ep: dict, tie_mode: int = TIE_REFERENCE) -> tuple[int, int, str | None]:
    """Replay one episode; returns (matching transitions, transitions, first mismatch description or None)."""
    s = state_from_json(ep["init"])
    ws = new_workspace()
    ok = 0
    first = None
    steps = ep.get("steps", [])
    for t, st in enumerate(steps):
        a = st["a"]
        step_ws(s, int(a[0]), int(a[1]), ws)
        got = state_to_json(s)
        code, winner = result(s)
        problems = []
        if canonical(got) != canonical(st["s"]):
            cg, ce = canonical(got), canonical(st["s"])
            problems += [k for k in cg if cg[k] != ce[k]]
        r = [int(reward(s, 0, tie_mode)), int(reward(s, 1, tie_mode))]
        if r != list(st["r"]):
            problems.append(f"r {r} != {st['r']}")
        if bool(is_done(s)) != bool(st["done"]):
            problems.append("done")
        if RESULT_NAMES[code] != st["result"]:
            problems.append(f"result {RESULT_NAMES[code]} != {st['result']}")
        if ("winners" in st) != (winner >= 0) or ("winners" in st and st["winners"] != [winner]):
            problems.append("winners")
        if problems:
            if first is None:
                first = f"step {t}: {', '.join(problems)}"
            s = state_from_json(st["s"])  # resynchronise so later transitions are judged on their own
        else:
            ok += 1
    return ok, len(steps), first


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pomrl.sim.conformance", description=__doc__.split("\n")[0])
    p.add_argument("files", nargs="+", help="trace files (.jsonl or .jsonl.gz)")
    p.add_argument("-v", "--verbose", action="store_true", help="print the first mismatch of each episode")
    args = p.parse_args(argv)
    total_ok = total = 0
    for path in args.files:
        f_ok = f_n = 0
        try:
            for e, ep in enumerate(read_episodes(path)):
                ok, n, first = replay_episode(ep)
                f_ok += ok
                f_n += n
                if first and args.verbose:
                    name = ep.get("scenario", ep.get("seed", ep.get("fuzz_id", e)))
                    print(f"  {path} episode {name}: {first}")
        except (OSError, ValueError, KeyError) as ex:
            print(f"{path}: error: {ex}")
            f_n += 1
        print(f"{path}: {f_ok}/{f_n} transitions match")
        total_ok += f_ok
        total += f_n
    print(f"conformance: {total_ok}/{total} transitions match")
    return 0 if total_ok == total and total > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
