"""Learning curves like the paper's figures: ``python -m pomrl.plot run=<sweep dir>`` (``make plot RUN=...``).

Finds every ``metrics.csv`` under ``run``; runs whose paths differ only in their ``seed=...`` folder are seeds of
one variant. Any column can be drawn (``metric=train/kill_rate``, ``metric=eval/greedy_reward_mean``, ...): the
rows where it is empty (NaN; e.g. the training columns of an evaluation row, or ``eval/...`` of a training row)
are skipped. For each variant the curve is the mean over seeds (bold line) with the standard deviation (n - 1, the
convention of docs/results.md) as a shaded band, against frames and against wall time, each seed interpolated onto
a common grid up to the shortest seed's end. Writes ``curves.png`` and ``curves.csv`` (the aggregated numbers the
plot was drawn from) into ``out``, and prints (and writes as ``final.csv``) a table of each variant's last logged
value: mean and standard deviation (n - 1) over seeds. A column with one value per run (the end-of-run evaluation,
``metric=eval/sample_reward_mean``) has no curve to draw; the table is still printed and written. With
``at=1,5,10`` it also prints (and writes as ``at.csv``) each seed's value at those minutes of wall time: the logged
row nearest each mark, the rule of the per-minute columns in docs/results.md, and the mean +- sd over seeds.
"""

from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

import numpy as np


def find_runs(root: Path) -> dict[str, list[Path]]:
    """{variant label: [metrics.csv of each seed]} under ``root``."""
    runs: dict[str, list[Path]] = {}
    for f in sorted(root.rglob("metrics.csv")):
        rel = f.parent.relative_to(root)
        parts = [p for p in rel.parts if not re.fullmatch(r"seed=\d+", p)]
        label = "/".join(parts) if parts else (root.name or "run")
        label = label.replace("cell=", "")
        runs.setdefault(label, []).append(f)
    return runs


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """The numeric columns of one metrics.csv (empty cells become NaN)."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return {}
    out = {}
    for k in rows[0]:
        vals = []
        for r in rows:
            try:
                vals.append(float(r[k]) if r[k] not in ("", None) else np.nan)
            except ValueError:
                vals.append(np.nan)
        out[k] = np.asarray(vals)
    return out


def read_runs(root: Path, found: dict[str, list[Path]] | None = None) -> dict[str, list[dict[str, np.ndarray]]]:
    """{variant label: [the numeric columns of each seed's metrics.csv]} under ``root`` (``found``: its
    :func:`find_runs`, if already listed), each file read once, in the order of :func:`find_runs`."""
    found = find_runs(root) if found is None else found
    return {label: [read_csv(f) for f in files] for label, files in found.items()}


def at_marks(
    tables: list[dict[str, np.ndarray]], metric: str, marks: list[float], axis: str = "wall_s", scale: float = 60.0
) -> np.ndarray:
    """(seeds, marks) array: each seed's ``metric`` on its logged row (``metric`` not empty) whose ``axis`` column is
    nearest each ``mark * scale`` (the first such row on a tie): minutes of wall time by default, millions of frames
    with ``axis="frames", scale=1e6``; NaN for a seed without that column, and for a mark the run did not reach (past
    its last logged row by more than its widest gap between logged rows)."""
    out = np.full((len(tables), len(marks)), np.nan)
    for i, d in enumerate(tables):
        if metric not in d or axis not in d:
            continue
        ok = np.isfinite(d[metric]) & np.isfinite(d[axis])
        if not ok.any():
            continue
        x, vals = d[axis][ok], d[metric][ok]
        reach = x.max() + (np.diff(x).max() if len(x) > 1 else 0.0)
        for j, m in enumerate(marks):
            if scale * m <= reach:
                out[i, j] = vals[int(np.argmin(np.abs(x - scale * m)))]
    return out


def sample_sd(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """The standard deviation over seeds with n - 1 (0 for a single seed), the convention of docs/results.md."""
    x = np.asarray(x, dtype=float)
    return x.std(axis, ddof=1) if x.shape[axis] > 1 else np.zeros_like(x.mean(axis))


def _smooth(y: np.ndarray, w: int) -> np.ndarray:
    if w <= 1 or len(y) < w:
        return y
    k = np.ones(w) / w
    ys = np.convolve(np.nan_to_num(y, nan=np.nanmean(y) if np.isfinite(y).any() else 0.0), k, mode="valid")
    return np.concatenate([y[: w - 1], ys])


def aggregate(tables: list[dict[str, np.ndarray]], metric: str, x: str, points: int, smooth: int):
    """(grid, mean, std, n_seeds) of ``metric`` against column ``x`` over the seeds' ``tables`` (:func:`read_csv`)."""
    curves = []
    for d in tables:
        if metric not in d or x not in d:
            continue
        ok = np.isfinite(d[metric]) & np.isfinite(d[x])
        if ok.sum() < 2:
            continue
        curves.append((d[x][ok], _smooth(d[metric][ok], smooth)))
    if not curves:
        return None
    end = min(c[0][-1] for c in curves)
    start = max(c[0][0] for c in curves)
    grid = np.linspace(start, end, points)
    ys = np.stack([np.interp(grid, cx, cy) for cx, cy in curves])
    return grid, ys.mean(0), sample_sd(ys), len(curves)


def final_table(runs: dict[str, list[dict[str, np.ndarray]]], metric: str = "train/reward_mean") -> list[dict]:
    """Per variant of ``runs`` (:func:`read_runs`): the last logged ``metric`` of each seed, with mean and std over
    seeds, and the run budget."""
    rows = []
    for label, tables in runs.items():
        finals, frames, walls = [], [], []
        for d in tables:
            if metric not in d or not np.isfinite(d[metric]).any():
                continue
            ok = np.isfinite(d[metric])
            finals.append(float(d[metric][ok][-1]))
            frames.append(float(d["frames"][ok][-1]) if "frames" in d else np.nan)
            walls.append(float(d["wall_s"][ok][-1]) if "wall_s" in d else np.nan)
        if finals:
            rows.append(
                {
                    "variant": label,
                    "seeds": len(finals),
                    "mean": float(np.mean(finals)),
                    "std": float(sample_sd(np.array(finals))),
                    "per_seed": " ".join(f"{v:+.2f}" for v in finals),
                    "frames": float(np.mean(frames)),
                    "wall_s": float(np.mean(walls)),
                }
            )
    return rows


def plot(
    root: Path,
    out: Path,
    metric: str = "train/reward_mean",
    points: int = 200,
    smooth: int = 1,
    title: str | None = None,
    runs: dict[str, list[dict[str, np.ndarray]]] | None = None,
) -> tuple[Path, Path]:
    """Draw the curves of every variant under ``root`` (``runs``: its :func:`read_runs`, if already read);
    returns (png path, csv path)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = read_runs(root) if runs is None else runs
    if not runs:
        raise ValueError(f"run: no metrics.csv under {root}")
    out.mkdir(parents=True, exist_ok=True)
    axes_spec = [("frames", "frames"), ("wall_s", "wall time (minutes)")]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    table = []
    for label, tables in runs.items():
        color = None
        for ax, (x, xlabel) in zip(axes, axes_spec):
            agg = aggregate(tables, metric, x, points, smooth)
            if agg is None:
                continue
            grid, mean, std, n = agg
            gx = grid / 60 if x == "wall_s" else grid
            (line,) = ax.plot(gx, mean, lw=2.2, color=color, label=f"{label} (n={n})")
            color = line.get_color()
            ax.fill_between(gx, mean - std, mean + std, color=color, alpha=0.2, lw=0)
            ax.set_xlabel(xlabel)
            for g, m, sd in zip(grid, mean, std):
                table.append({"variant": label, "x": x, "value": g, "mean": m, "std": sd, "seeds": n})
    if not table:
        raise ValueError(
            f"metric: no run under {root} has 2 or more logged values of {metric!r} (with 'frames' and 'wall_s')"
        )
    for ax in axes:
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle(title or root.name)
    fig.tight_layout()
    png, csv_path = out / "curves.png", out / "curves.csv"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    with open(csv_path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["variant", "x", "value", "mean", "std", "seeds"])
        w.writeheader()
        w.writerows(table)
    return png, csv_path


USAGE = """usage: python -m pomrl.plot run=DIR [metric=COLUMN] [smooth=N] [points=N] [out=DIR] [title=TEXT]

  run     a sweep directory (multirun/...) or a run directory holding */metrics.csv (required)
  metric  the CSV column to plot (default train/reward_mean: the model-free workers' mean episodic reward;
          any column of metrics.csv, e.g. train/kill_rate, adam/conv1, eval/greedy_reward_mean; empty cells skipped)
  smooth  moving-average window over log rows before aggregating (default 1 = none)
  points  grid points for aggregating seeds (default 200)
  out     output directory (default RUN/plots)
  title   figure title (default the run directory's name)
  at      minutes of wall time, comma-separated (e.g. at=1,5,10,15,20): also print each seed's value of metric
          at the logged row nearest each mark, and the mean +- sd over seeds (written as OUT/at.csv)"""


def parse_key_values(argv: list[str], opts: dict, prog: str, usage: str) -> dict:
    """Fill ``opts`` (its keys are the allowed ones, its values the defaults) from ``key=value`` arguments, the form
    of the Hydra entry points; ``-h`` prints ``usage``; anything else is a one-line error naming ``prog``."""
    for a in argv:
        if a in ("-h", "--help"):
            print(usage)
            sys.exit(0)
        k, sep, v = a.partition("=")
        if not sep or k not in opts:
            sys.exit(f"{prog}: unknown argument {a!r} (expected key=value with key in {', '.join(opts)})")
        opts[k] = v
    return opts


def parse_minutes(text: str, prog: str, unit: str = "minutes") -> list[float]:
    """``at=1,5,10``: minutes of wall time (or another ``unit``) >= 0, comma-separated; a one-line error naming
    ``prog`` otherwise."""
    try:
        minutes = [float(m) for m in text.split(",")]
    except ValueError:
        minutes = []
    if not minutes or any(not np.isfinite(m) or m < 0 for m in minutes):
        sys.exit(f"{prog}: at must be {unit} >= 0, comma-separated (e.g. at=1,5,10), got {text!r}")
    return minutes


def parse_args(argv: list[str]) -> dict:
    """``key=value`` arguments (the same form as the Hydra entry points)."""
    opts = {
        "metric": "train/reward_mean",
        "smooth": "1",
        "points": "200",
        "out": None,
        "title": None,
        "run": None,
        "at": None,
    }
    parse_key_values(argv, opts, "plot", USAGE)
    if not opts["run"]:
        sys.exit("plot: run=DIR is required (a sweep or run directory)")
    for k in ("smooth", "points"):
        if not opts[k].isdigit() or int(opts[k]) < 1:
            sys.exit(f"plot: {k} must be a positive integer, got {opts[k]!r}")
    if opts["at"] is not None:
        opts["at"] = parse_minutes(opts["at"], "plot")
    return opts


def print_at_table(
    found: dict[str, list[Path]],
    runs: dict[str, list[dict[str, np.ndarray]]],
    metric: str,
    minutes: list[float],
    out: Path,
) -> None:
    """Print, and write as ``out/at.csv``, :func:`at_marks` (minutes) of every seed of every variant of ``runs`` (its
    :func:`read_runs` of ``found``; each seed named by its folder) and each variant's mean +- sd (n - 1) over seeds."""
    marks = [f"{m:g}" for m in minutes]
    print(f"| variant | seed | {metric} at {' / '.join(marks)} min |")
    print("|---|---|---|")
    rows = []
    for label, tables in runs.items():
        vals = at_marks(tables, metric, minutes)
        for f, v in zip(found[label], vals):
            rows.append({"variant": label, "seed": f.parent.name, **dict(zip(marks, v))})
            print(f"| {label} | {f.parent.name} | {' '.join(f'{x:+.2f}' for x in v)} |")
        vals = vals[np.isfinite(vals).all(axis=1)]  # seeds that logged the column
        if len(vals) > 1:
            mean, sd = vals.mean(axis=0), sample_sd(vals)
            rows.append({"variant": label, "seed": "mean", **dict(zip(marks, mean))})
            rows.append({"variant": label, "seed": "sd", **dict(zip(marks, sd))})
            print(f"| {label} | mean +- sd | {' '.join(f'{a:+.2f} +- {b:.2f}' for a, b in zip(mean, sd))} |")
    with open(out / "at.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["variant", "seed", *marks])
        w.writeheader()
        w.writerows(rows)
    print(f"plot: values at {' / '.join(marks)} minutes: {out / 'at.csv'}")


def main(argv: list[str] | None = None) -> None:
    o = parse_args(sys.argv[1:] if argv is None else argv)
    root = Path(o["run"])
    if not root.is_dir():
        sys.exit(f"plot: run: {root} is not a directory")
    out = Path(o["out"]) if o["out"] else root / "plots"
    found = find_runs(root)
    runs = read_runs(root, found)
    table = final_table(runs, o["metric"])
    try:
        png, csv_path = plot(root, out, o["metric"], int(o["points"]), int(o["smooth"]), o["title"], runs=runs)
    except ValueError as e:
        if not table:
            sys.exit(f"plot: {e}")
        # one value per run (e.g. the end-of-run eval/ row): no curve, but the table over seeds still stands
        print(f"plot: no curve drawn ({e}); the last values only", file=sys.stderr)
        png = csv_path = None
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "final.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(table[0]))
        w.writeheader()
        w.writerows(table)
    print(f"| variant | seeds | final {o['metric']} (mean +- std) | per seed | frames/run | wall s/run |")
    print("|---|---|---|---|---|---|")
    for r in table:
        print(
            f"| {r['variant']} | {r['seeds']} | {r['mean']:+.3f} +- {r['std']:.3f} | {r['per_seed']} "
            f"| {r['frames']:,.0f} | {r['wall_s']:.0f} |"
        )
    if o["at"] is not None:
        print_at_table(found, runs, o["metric"], o["at"], out)
    if png is None:
        print(f"plot: final values: {out / 'final.csv'}")
    else:
        print(f"plot: {png} (data: {csv_path}, final values: {out / 'final.csv'})")


if __name__ == "__main__":
    main()
