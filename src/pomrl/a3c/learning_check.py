"""Plot learning curves of training runs side by side: ``python -m pomrl.a3c.learning_check RUN[=LABEL] ...
--out docs/img/learning_check.png``.

Reads each run's ``metrics.csv`` (model-free workers only: the ``train/`` columns) and draws, against wall-clock
minutes, the windowed mean episodic reward, the suicide rate, the mean episode length and the policy entropy.
Prints a one-line summary per run (last row and frames/s).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from .metrics import read_metrics

PANELS = (
    ("train/reward_mean", "mean episodic reward (last 100 episodes)"),
    ("train/suicide_rate", "suicide rate (last 100 episodes)"),
    ("train/episode_len", "episode length, steps (last 100 episodes)"),
    ("loss/entropy", "policy entropy (nats; uniform = 1.79)"),
)


def summary(label: str, m: dict[str, np.ndarray]) -> str:
    """One line: frames, time, mean frames/s, and the final windowed figures."""

    def last(key):
        v = m[key][~np.isnan(m[key])]
        return v[-1] if len(v) else math.nan

    return (
        f"{label}: {int(m['frames'][-1]):,} frames in {m['wall_s'][-1]:.0f} s "
        f"({m['frames'][-1] / max(m['wall_s'][-1], 1e-9):,.0f} frames/s incl. start-up), "
        f"{int(m['train/episodes'][-1]):,} model-free episodes; last window: reward {last('train/reward_mean'):.3f}, "
        f"win {last('train/win_rate'):.2f}, suicide {last('train/suicide_rate'):.2f}, "
        f"length {last('train/episode_len'):.0f}"
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pomrl.a3c.learning_check", description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", help="run directories, optionally RUN=LABEL")
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument("--title", default="Mini-Pommerman vs Static, model-free workers")
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for spec in args.runs:
        path, _, label = spec.partition("=")
        csv = Path(path) / "metrics.csv"
        if not csv.is_file():
            print(f"error: {csv}: no such file", file=sys.stderr)
            return 2
        m = read_metrics(csv)
        label = label or Path(path).name
        print(summary(label, m))
        minutes = m["wall_s"] / 60.0
        for ax, (key, title) in zip(axes.flat, PANELS):
            ax.plot(minutes, m[key], label=label)
            ax.set_title(title, fontsize=10)
            ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("wall-clock minutes")
    axes[0][0].legend(fontsize=9)
    fig.suptitle(args.title)
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
