"""Speed benchmarks: ``python -m pomrl.bench [--only GROUP[,GROUP]] [--json PATH]``.

Each group lives next to the code it measures (``pomrl.<room>.benchmark.run(quick)``) and returns
``{figure: {"value": float, "unit": str, "target": str | None, "reference": str | None}}``. This script prints
one table and, with ``--json``, writes a flat ``{figure: value}`` object (plus ``_details`` with units, targets and
the machine). Timings are medians of several repeats on one core unless the figure says otherwise.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys
import time

GROUPS = {
    "sim": "pomrl.sim.benchmark",
    "agents": "pomrl.agents.benchmark",
    "features": "pomrl.features.benchmark",
    "env": "pomrl.envs.benchmark",
    "mcts": "pomrl.mcts.benchmark",
    "net": "pomrl.models.benchmark",
    "train": "pomrl.a3c.benchmark",
    "workers": "pomrl.a3c.startup_benchmark",
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pomrl.bench", description="pomrl speed benchmarks")
    p.add_argument("--only", default=",".join(GROUPS), help=f"comma-separated groups: {', '.join(GROUPS)}")
    p.add_argument("--json", default=None, help="write the figures to this JSON file")
    p.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run, not for reporting)")
    args = p.parse_args(argv)
    groups = [g.strip() for g in args.only.split(",") if g.strip()]
    for g in groups:
        if g not in GROUPS:
            p.error(f"unknown group {g!r}; expected one of {', '.join(GROUPS)}")
    rows: dict[str, dict] = {}
    for g in groups:
        t0 = time.perf_counter()
        mod = importlib.import_module(GROUPS[g])
        res = mod.run(quick=args.quick)
        for name, row in res.items():
            rows[name] = dict(row, group=g)
        print(f"[{g}: {time.perf_counter() - t0:.1f} s]", file=sys.stderr)
    w = max([len(n) for n in rows] + [6])
    print(f"{'figure':<{w}}  {'value':>14}  {'unit':<10}  {'target':<14}  reference")
    for name, row in rows.items():
        v = row["value"]
        vs = f"{v:,.1f}" if isinstance(v, float) and abs(v) >= 100 else f"{v:,.3g}"
        unit, target, ref = row.get("unit", ""), row.get("target") or "", row.get("reference") or ""
        print(f"{name:<{w}}  {vs:>14}  {unit:<10}  {target:<14}  {ref}")
    if args.json:
        out = {n: r["value"] for n, r in rows.items()}
        out["_details"] = {
            "figures": rows,
            "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()},
            "time": time.strftime("%Y-%m-%dT%H:%M:%S"),
        }
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
