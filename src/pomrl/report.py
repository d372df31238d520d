"""The per-seed rows of docs/results.md's tables: ``python -m pomrl.report run=<sweep dir> at=1,5,10`` (``make
report RUN=... ARGS=...``).

For every run under ``run`` (a folder holding ``metrics.csv``; seeds grouped as :mod:`pomrl.plot` groups them) it
prints one Markdown row: the frames of the model-free and demonstrator workers at the run's last training row,
each ``columns`` value at the minute marks ``at`` (the logged row nearest each mark, :func:`pomrl.plot.at_marks`;
with ``by=frames`` the marks are millions of frames, all workers, so that variants compare at equal frames),
the policy's bomb rate on the last row, and the end-of-run evaluation from the run's ``eval.json`` (mean reward
and W/L/T of the sampled and the greedy policy; ``-`` where the run has none). Each variant with two or more seeds
gets a row of means +- sd (n - 1) over its seeds. The rows are also written as ``report.csv`` into ``out``.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np

from .plot import at_marks, find_runs, parse_key_values, parse_minutes, read_runs, sample_sd

DEFAULT_COLUMNS = ("train/reward_mean", "train/suicide_rate", "train/episode_len")
#: report's ``by=``: the column the marks ``at`` read, the scale of one mark, the marks' unit in the header and in
#: the error for a bad ``at``
AXES = {"minutes": ("wall_s", 60.0, "min", "minutes"), "frames": ("frames", 1e6, "M frames", "millions of frames")}
EVAL_MODES = ("sample", "greedy")


def _fmt(column: str, v: float) -> str:
    if not np.isfinite(v):
        return "-"
    if column.endswith("episode_len"):
        return str(round(v))
    return f"{v:+.2f}" if column.endswith("reward_mean") else f"{v:.2f}"


def _fmt_sd(column: str, sd: float) -> str:
    return str(round(sd)) if column.endswith("episode_len") else f"{sd:.2f}"


def _last(d: dict[str, np.ndarray], column: str) -> float:
    """The column's value on the last row where ``train/reward_mean`` is logged (a training row), NaN if none."""
    if column not in d or "train/reward_mean" not in d:
        return float("nan")
    rows = np.flatnonzero(np.isfinite(d["train/reward_mean"]))
    return float(d[column][rows[-1]]) if len(rows) else float("nan")


def _eval(run_dir: Path) -> dict[str, dict]:
    path = run_dir / "eval.json"
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON ({e.msg}, line {e.lineno})") from None
    return {m: data[m] for m in EVAL_MODES if isinstance(data.get(m), dict)}


def report_rows(root: Path, minutes: list[float], columns=DEFAULT_COLUMNS, by: str = "minutes") -> list[dict]:
    """One dict per run under ``root`` (``variant``, ``seed``, ``frames_train``, ``frames_demo``, each
    ``<column>@<mark>``, ``bomb_rate``, ``<mode>_reward`` / ``<mode>_wlt``), then a ``seed = "mean +- sd"`` row
    per variant with two or more seeds (its numeric entries are (mean, sd) pairs). ``by``: the marks are minutes
    of wall time (``minutes``) or millions of frames (``frames``), :data:`AXES`."""
    axis, scale = AXES[by][:2]
    found = find_runs(root)
    runs = read_runs(root, found)
    rows = []
    for label, tables in runs.items():
        at = {c: at_marks(tables, c, minutes, axis, scale) for c in columns}
        mine = []
        for i, (f, d) in enumerate(zip(found[label], tables)):
            row = {
                "variant": label,
                "seed": f.parent.name.replace("seed=", ""),
                "frames_train": _last(d, "train/frames"),
                "frames_demo": _last(d, "demo/frames"),
            }
            for c in columns:
                row.update({f"{c}@{m:g}": float(v) for m, v in zip(minutes, at[c][i])})
            row["bomb_rate"] = _last(d, "train/bomb_rate")
            ev = _eval(f.parent)
            for m in EVAL_MODES:
                e = ev.get(m)
                row[f"{m}_reward"] = float(e["mean_reward"]) if e else float("nan")
                row[f"{m}_wlt"] = f"{e['W']}/{e['L']}/{e['T']}" if e else "-"
            mine.append(row)
        rows += mine
        if len(mine) > 1:
            summary = {"variant": label, "seed": "mean +- sd"}
            for k, v in mine[0].items():
                if isinstance(v, float):
                    x = np.array([r[k] for r in mine])
                    summary[k] = (float(x.mean()), float(sample_sd(x))) if np.isfinite(x).all() else None
            rows.append(summary)
    return rows


def markdown(rows: list[dict], minutes: list[float], columns=DEFAULT_COLUMNS, by: str = "minutes") -> list[str]:
    """The rows as a Markdown table in the layout of docs/results.md."""
    marks = " / ".join(f"{m:g}" for m in minutes)
    head = [f"{c} at {marks} {AXES[by][2]}" for c in columns]
    lines = [
        "| variant | seed | frames, model-free + demonstrator | "
        + " | ".join(head)
        + " | policy bomb rate (end) | eval, sampled (W/L/T) | eval, greedy (W/L/T) |",
        "|" + "---|" * (6 + len(columns)),
    ]
    for r in rows:
        if r["seed"] == "mean +- sd":
            cells = [""]  # frames: per seed only
            for c in columns:
                pairs = [r.get(f"{c}@{m:g}") for m in minutes]
                cells.append(" ".join("-" if p is None else f"{_fmt(c, p[0])} +- {_fmt_sd(c, p[1])}" for p in pairs))
            cells.append("")
            for m in EVAL_MODES:
                p = r.get(f"{m}_reward")
                cells.append("-" if p is None else f"{p[0]:+.2f} +- {p[1]:.2f}")
        else:
            cells = [f"{r['frames_train'] / 1e6:.2f} + {np.nan_to_num(r['frames_demo']) / 1e6:.2f} M"]
            for c in columns:
                cells.append(" ".join(_fmt(c, r[f"{c}@{m:g}"]) for m in minutes))
            b = r["bomb_rate"]
            cells.append("-" if not np.isfinite(b) else f"{b:.2f}" if b >= 0.01 else f"{b:.3f}")
            for m in EVAL_MODES:
                v = r[f"{m}_reward"]
                cells.append("-" if not np.isfinite(v) else f"{v:+.2f} ({r[f'{m}_wlt']})")
        label = r["variant"].removeprefix("variant=") if "," not in r["variant"] else r["variant"]
        lines.append(f"| `{label}` | {r['seed']} | " + " | ".join(cells) + " |")
    return lines


USAGE = """usage: python -m pomrl.report run=DIR at=MARKS [by=minutes|frames] [columns=COL,COL,...] [out=DIR]

  run      a sweep directory (multirun/..., docs/runs/...) holding */metrics.csv (required)
  at       the marks, comma-separated (required): minutes of wall time (e.g. at=1,2,5,8,10), or with by=frames
           millions of frames, all workers (e.g. at=1,2,3)
  by       minutes (default) | frames: compare the runs at equal wall time or at equal frames
  columns  metrics.csv columns to show at those marks (default train/reward_mean,train/suicide_rate,
           train/episode_len)
  out      where report.csv goes (default RUN/plots)"""


def parse_args(argv: list[str]) -> dict:
    opts = {"run": None, "at": None, "by": "minutes", "columns": ",".join(DEFAULT_COLUMNS), "out": None}
    parse_key_values(argv, opts, "report", USAGE)
    if not opts["run"] or not opts["at"]:
        sys.exit("report: run=DIR and at=MINUTES are required (e.g. run=docs/runs/fig3b_paper at=1,5,10)")
    if opts["by"] not in AXES:
        sys.exit(f"report: by must be {' | '.join(AXES)}, got {opts['by']!r}")
    opts["at"] = parse_minutes(opts["at"], "report", AXES[opts["by"]][3])
    opts["columns"] = tuple(c for c in opts["columns"].split(",") if c)
    if not opts["columns"]:
        sys.exit("report: columns must name at least one metrics.csv column")
    return opts


def main(argv: list[str] | None = None) -> None:
    o = parse_args(sys.argv[1:] if argv is None else argv)
    root = Path(o["run"])
    if not root.is_dir():
        sys.exit(f"report: run: {root} is not a directory")
    try:
        rows = report_rows(root, o["at"], o["columns"], o["by"])
    except ValueError as e:
        sys.exit(f"report: {e}")
    if not rows:
        sys.exit(f"report: run: no metrics.csv under {root}")
    print("\n".join(markdown(rows, o["at"], o["columns"], o["by"])))
    out = Path(o["out"]) if o["out"] else root / "plots"
    out.mkdir(parents=True, exist_ok=True)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / "report.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v[0]} +- {v[1]}" if isinstance(v, tuple) else v) for k, v in r.items()})
    print(f"report: {out / 'report.csv'}")


if __name__ == "__main__":
    main()
