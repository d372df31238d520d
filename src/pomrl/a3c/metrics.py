"""Learning-curve bookkeeping in the parent: episode windows, loss means, and the per-run ``metrics.csv``.

Workers send, per update, the episodes that ended in it (reward, outcome, suicide, length) and the loss terms;
the parent keeps the last ``window`` episodes of the model-free workers (``train/...``, the paper's curves) and
of the demonstrators (``demo/...``) apart, and averages the losses over the updates since the last row.
"""

from __future__ import annotations

import csv
import math
import os
from collections import deque
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

#: the episode columns (one set for ``train/``, one for ``demo/``)
EPISODE_STATS = ("episodes", "reward_mean", "win_rate", "loss_rate", "tie_rate", "suicide_rate", "episode_len")
#: loss columns: A3C terms from the model-free workers, the demonstrators' terms under ``demo/``
TRAIN_LOSSES = ("objective", "critic", "entropy_bonus", "entropy")
DEMO_LOSSES = ("objective", "critic", "entropy_bonus", "entropy", "imitation", "imitation_agreement")

COLUMNS = (
    ["frames", "episodes", "updates", "wall_s", "fps", "cpu_s", "train/frames", "demo/frames"]
    + [f"train/{s}" for s in EPISODE_STATS]
    + [f"demo/{s}" for s in EPISODE_STATS]
    + [f"loss/{k}" for k in TRAIN_LOSSES]
    + [f"demo/loss_{k}" for k in DEMO_LOSSES]
)

#: one episode record sent by a worker: (reward, outcome (+1/-1/0), suicide (0/1), length in steps)
EPISODE_FIELDS = 4


class EpisodeWindow:
    """The last ``size`` episodes of one group of workers, plus the group's total episode count."""

    def __init__(self, size: int) -> None:
        self.episodes: deque[tuple[float, float, float, float]] = deque(maxlen=size)
        self.total = 0

    def add(self, records: np.ndarray) -> None:
        """Add a ``[n, 4]`` array of (reward, outcome, suicide, length) records."""
        for row in np.asarray(records, dtype=np.float64).reshape(-1, EPISODE_FIELDS):
            self.episodes.append(tuple(row))
        self.total += len(np.asarray(records).reshape(-1, EPISODE_FIELDS))

    def stats(self) -> dict[str, float]:
        """Mean reward, win / loss / tie / suicide rates and mean length over the window (NaN when empty)."""
        if not self.episodes:
            nan = math.nan
            return dict(zip(EPISODE_STATS, (self.total, nan, nan, nan, nan, nan, nan)))
        a = np.array(self.episodes)
        return {
            "episodes": self.total,
            "reward_mean": float(a[:, 0].mean()),
            "win_rate": float((a[:, 1] > 0).mean()),
            "loss_rate": float((a[:, 1] < 0).mean()),
            "tie_rate": float((a[:, 1] == 0).mean()),
            "suicide_rate": float(a[:, 2].mean()),
            "episode_len": float(a[:, 3].mean()),
        }


class LossMeans:
    """Running means of named loss terms since the last :meth:`pop`."""

    def __init__(self) -> None:
        self.sums: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    def add(self, logs: Mapping[str, float]) -> None:
        for k, v in logs.items():
            self.sums[k] = self.sums.get(k, 0.0) + float(v)
            self.counts[k] = self.counts.get(k, 0) + 1

    def pop(self) -> dict[str, float]:
        """The means since the last call (keys seen at least once), then reset."""
        out = {k: self.sums[k] / self.counts[k] for k in self.sums}
        self.sums, self.counts = {}, {}
        return out


class Metrics:
    """Everything the parent aggregates between log rows."""

    def __init__(self, window: int) -> None:
        self.train = EpisodeWindow(window)
        self.demo = EpisodeWindow(window)
        self.train_losses = LossMeans()
        self.demo_losses = LossMeans()
        self.train_frames = 0
        self.demo_frames = 0
        self.cpu_s: dict[int, float] = {}
        self.cpu_s_before = 0.0

    def add_update(
        self, is_demo: bool, frames: int, logs: Mapping[str, float], episodes: np.ndarray, rank: int = 0
    ) -> None:
        """Record one worker update (``logs["cpu_s"]``, if there, is the worker's CPU time so far)."""
        logs = dict(logs)
        if "cpu_s" in logs:
            self.cpu_s[rank] = float(logs.pop("cpu_s"))
        if is_demo:
            self.demo_frames += frames
            self.demo_losses.add(logs)
            self.demo.add(episodes)
        else:
            self.train_frames += frames
            self.train_losses.add(logs)
            self.train.add(episodes)

    def row(self, frames: int, episodes: int, updates: int, wall_s: float, fps: float) -> dict[str, float]:
        """One CSV row (missing values are NaN) and reset the loss means."""
        row: dict[str, float] = dict.fromkeys(COLUMNS, math.nan)
        row.update(frames=frames, episodes=episodes, updates=updates, wall_s=round(wall_s, 3), fps=fps)
        row["cpu_s"] = round(self.cpu_s_before + sum(self.cpu_s.values()), 3)
        row["train/frames"] = self.train_frames
        row["demo/frames"] = self.demo_frames
        for k, v in self.train.stats().items():
            row[f"train/{k}"] = v
        for k, v in self.demo.stats().items():
            row[f"demo/{k}"] = v
        for k, v in self.train_losses.pop().items():
            if f"loss/{k}" in row:
                row[f"loss/{k}"] = v
        for k, v in self.demo_losses.pop().items():
            if f"demo/loss_{k}" in row:
                row[f"demo/loss_{k}"] = v
        return row

    def state(self) -> dict:
        """The counters a resumed run continues from (group episode and frame totals)."""
        return {
            "train_episodes": self.train.total,
            "demo_episodes": self.demo.total,
            "train_frames": self.train_frames,
            "demo_frames": self.demo_frames,
            "cpu_s": self.cpu_s_before + sum(self.cpu_s.values()),
        }

    def load_state(self, state: Mapping) -> None:
        self.train.total = int(state.get("train_episodes", 0))
        self.demo.total = int(state.get("demo_episodes", 0))
        self.train_frames = int(state.get("train_frames", 0))
        self.demo_frames = int(state.get("demo_frames", 0))
        self.cpu_s_before = float(state.get("cpu_s", 0.0))


class CSVWriter:
    """Append rows to ``path`` (header written only when the file is new or empty); flushed every row."""

    def __init__(self, path: str | os.PathLike, columns: Iterable[str] = COLUMNS) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:
            with open(self.path, newline="") as f:
                header = next(csv.reader(f), [])
            if header != self.columns:
                raise ValueError(f"{self.path}: its columns differ from this version's metrics; not appending")
        self.file = open(self.path, "a", newline="")
        self.writer = csv.DictWriter(self.file, fieldnames=self.columns)
        if new:
            self.writer.writeheader()
            self.file.flush()

    def write(self, row: Mapping[str, float]) -> None:
        self.writer.writerow({k: _fmt(row.get(k, math.nan)) for k in self.columns})
        self.file.flush()

    def close(self) -> None:
        self.file.close()


def _fmt(v) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        return f"{v:.6g}"
    return str(v)


def read_metrics(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a ``metrics.csv`` back as ``{column: float array}`` (empty cells are NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    return {k: np.array([float(r[k]) if r[k] != "" else math.nan for r in rows]) for k in rows[0]}
