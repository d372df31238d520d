"""Learning-curve bookkeeping in the parent: episode windows, loss means, and the per-run ``metrics.csv``.

Workers send, per update, the episodes that ended in it (reward, outcome, suicide, length, kill, discounted
return), the loss terms and the number of Bomb actions they played; the parent keeps the last ``window``
episodes of the model-free workers (``train/...``, the paper's curves) and of the demonstrators (``demo/...``)
apart, averages the losses over the updates since the last row, and adds the Adam step sizes per layer
(:func:`adam_step_sizes`) and the evaluation rows (``eval/...``, :func:`eval_row`).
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
EPISODE_STATS = (
    "episodes",
    "reward_mean",
    "win_rate",
    "loss_rate",
    "tie_rate",
    "suicide_rate",
    "kill_rate",
    "episode_len",
    "discounted_return",
)
#: per group: the share of Bomb (action 5) among the actions played since the last row
ACTION_STATS = ("bomb_rate",)
#: the layers of the paper network whose Adam step size is logged (``adam/<layer>``; :func:`layer_parameters`)
ADAM_LAYERS = ("conv1", "conv2", "conv3", "conv4", "dense", "policy", "value")
#: the evaluation columns, per policy mode (``eval/<mode>_<stat>``; one row per evaluation)
EVAL_MODES = ("greedy", "sample")
EVAL_STATS = ("reward_mean", "win_rate", "ci_lo", "ci_hi")
#: loss columns: A3C terms from the model-free workers, the demonstrators' terms under ``demo/``
TRAIN_LOSSES = ("objective", "critic", "entropy_bonus", "entropy", "replay_loss", "replay_agreement", "replay_fill")
TRAIN_LOSSES += ("safety", "unsafe_mass")  # algo.safety_coeff
TRAIN_LOSSES += ("safety_net_bce", "safety_net_miss", "safety_net_block")  # algo.safety_net_coeff
TRAIN_LOSSES += ("filter_leak",)  # algo.filter_leak
TRAIN_LOSSES += ("student_ce", "student_hinge", "student_unsafe_mass", "student_agreement")  # algo.student_coeff
DEMO_LOSSES = ("objective", "critic", "entropy_bonus", "entropy", "imitation", "imitation_agreement")
DEMO_LOSSES += ("imitation_target_entropy", "replay_loss", "replay_agreement", "replay_fill")
DEMO_LOSSES += ("planner_share", "rollouts_mean", "rollouts_p90", "opp_model_acc")  # mcts research options
DEMO_LOSSES += ("demo_weight",)  # algo.demo_share
DEMO_LOSSES += ("safety", "unsafe_mass")  # algo.safety_coeff
DEMO_LOSSES += ("safety_net_bce", "safety_net_miss", "safety_net_block")  # algo.safety_net_coeff
DEMO_LOSSES += ("student_ce", "student_hinge", "student_unsafe_mass", "student_agreement")  # algo.student_coeff
#: per group: the critic's explained variance and the worker's seconds per update in each phase (worker.py)
HEALTH = ("explained_variance", "collect_s", "loss_s", "push_s")
TRAIN_LOSSES += HEALTH
DEMO_LOSSES += HEALTH

#: the columns an evaluation row carries besides ``eval/...`` (cumulative counters; the rest is empty)
COUNTER_COLUMNS = (
    "frames",
    "episodes",
    "updates",
    "wall_s",
    "cpu_s",
    "train/frames",
    "demo/frames",
    "train/episodes",
    "demo/episodes",
)


def metric_columns(adam_layers: Iterable[str] = ADAM_LAYERS) -> list[str]:
    """The ``metrics.csv`` header of a run whose network has the layers ``adam_layers``."""
    return (
        ["frames", "episodes", "updates", "wall_s", "fps", "cpu_s", "train/frames", "demo/frames"]
        + [f"train/{s}" for s in EPISODE_STATS + ACTION_STATS]
        + [f"demo/{s}" for s in EPISODE_STATS + ACTION_STATS]
        + ["demo/policy_bomb_prob"]
        + [f"loss/{k}" for k in TRAIN_LOSSES]
        + [f"demo/loss_{k}" for k in DEMO_LOSSES]
        + [f"adam/{name}" for name in adam_layers]
        + [f"eval/{m}_{s}" for m in EVAL_MODES for s in EVAL_STATS]
    )


#: the header for the paper network
COLUMNS = metric_columns()

#: one episode record sent by a worker: (reward, outcome (+1/-1/0), suicide (0/1), length in steps, kill (0/1),
#: discounted return from the episode's first step, sum_t gamma^t r_t)
EPISODE_FIELDS = 6


class EpisodeWindow:
    """The last ``size`` episodes of one group of workers, plus the group's total episode count."""

    def __init__(self, size: int) -> None:
        self.episodes: deque[tuple[float, float, float, float]] = deque(maxlen=size)
        self.total = 0

    def add(self, records: np.ndarray) -> None:
        """Add a ``[n, EPISODE_FIELDS]`` array of records (see :data:`EPISODE_FIELDS`)."""
        for row in np.asarray(records, dtype=np.float64).reshape(-1, EPISODE_FIELDS):
            self.episodes.append(tuple(row))
        self.total += len(np.asarray(records).reshape(-1, EPISODE_FIELDS))

    def stats(self) -> dict[str, float]:
        """Mean reward, win / loss / tie / suicide / kill rates, mean length and mean discounted return over the
        window (NaN when empty)."""
        if not self.episodes:
            return {"episodes": self.total, **dict.fromkeys(EPISODE_STATS[1:], math.nan)}
        a = np.array(self.episodes)
        return {
            "episodes": self.total,
            "reward_mean": float(a[:, 0].mean()),
            "win_rate": float((a[:, 1] > 0).mean()),
            "loss_rate": float((a[:, 1] < 0).mean()),
            "tie_rate": float((a[:, 1] == 0).mean()),
            "suicide_rate": float(a[:, 2].mean()),
            "kill_rate": float(a[:, 4].mean()),
            "episode_len": float(a[:, 3].mean()),
            "discounted_return": float(a[:, 5].mean()),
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

    def __init__(self, window: int, columns: Iterable[str] = COLUMNS) -> None:
        self.columns = list(columns)
        self.train = EpisodeWindow(window)
        self.demo = EpisodeWindow(window)
        self.train_losses = LossMeans()
        self.demo_losses = LossMeans()
        self.train_frames = 0
        self.demo_frames = 0
        self.cpu_s: dict[int, float] = {}
        self.cpu_s_before = 0.0
        #: per group (False: train, True: demo): [Bomb actions, acted steps] since the last row
        self.actions = {False: [0, 0], True: [0, 0]}

    def add_update(
        self, is_demo: bool, frames: int, logs: Mapping[str, float], episodes: np.ndarray, rank: int = 0
    ) -> None:
        """Record one worker update of ``frames`` acted steps (``logs["cpu_s"]``, if there, is the worker's CPU
        time so far; ``logs["bombs"]`` the number of those steps whose behaviour action was Bomb)."""
        logs = dict(logs)
        if "cpu_s" in logs:
            self.cpu_s[rank] = float(logs.pop("cpu_s"))
        if "bombs" in logs:
            counts = self.actions[bool(is_demo)]
            counts[0] += int(logs.pop("bombs"))
            counts[1] += int(frames)
        if is_demo:
            self.demo_frames += frames
            self.demo_losses.add(logs)
            self.demo.add(episodes)
        else:
            self.train_frames += frames
            self.train_losses.add(logs)
            self.train.add(episodes)

    def row(
        self,
        frames: int,
        episodes: int,
        updates: int,
        wall_s: float,
        fps: float,
        adam: Mapping[str, float] | None = None,
    ) -> dict[str, float]:
        """One CSV row (missing values are NaN) and reset the loss means and action counts. ``adam``: the step
        size per layer (:func:`adam_step_sizes`)."""
        row: dict[str, float] = dict.fromkeys(self.columns, math.nan)
        row.update(frames=frames, episodes=episodes, updates=updates, wall_s=round(wall_s, 3), fps=fps)
        row["cpu_s"] = round(self.cpu_s_before + sum(self.cpu_s.values()), 3)
        row["train/frames"] = self.train_frames
        row["demo/frames"] = self.demo_frames
        for k, v in self.train.stats().items():
            row[f"train/{k}"] = v
        for k, v in self.demo.stats().items():
            row[f"demo/{k}"] = v
        for group, (bombs, steps) in self.actions.items():
            if steps:
                row[f"{'demo' if group else 'train'}/bomb_rate"] = bombs / steps
        self.actions = {False: [0, 0], True: [0, 0]}
        for k, v in self.train_losses.pop().items():
            if f"loss/{k}" in row:
                row[f"loss/{k}"] = v
        for k, v in self.demo_losses.pop().items():
            if k == "policy_bomb_prob":
                row["demo/policy_bomb_prob"] = v
            elif f"demo/loss_{k}" in row:
                row[f"demo/loss_{k}"] = v
        for name, v in (adam or {}).items():
            row[f"adam/{name}"] = v
        return row

    def eval_row(self, counters: Mapping[str, float], results: Mapping[str, Mapping]) -> dict[str, float]:
        """The row of one evaluation: the cumulative counters (``frames, episodes, updates, wall_s`` from
        ``counters``; CPU time, group frames and episodes from here), ``eval/<mode>_<stat>`` for each mode of
        ``results`` (``{mode: pomrl.agents.arena.summarize(...)}``) and NaN elsewhere (plots skip those)."""
        row: dict[str, float] = dict.fromkeys(self.columns, math.nan)
        row.update({k: counters[k] for k in ("frames", "episodes", "updates")}, wall_s=round(counters["wall_s"], 3))
        row["cpu_s"] = round(self.cpu_s_before + sum(self.cpu_s.values()), 3)
        row.update({"train/frames": self.train_frames, "demo/frames": self.demo_frames})
        row.update({"train/episodes": self.train.total, "demo/episodes": self.demo.total})
        for mode, s in results.items():
            lo, hi = s["ci95"]
            stats = {"reward_mean": s["mean_reward"], "win_rate": s["W"] / s["games"], "ci_lo": lo, "ci_hi": hi}
            for k, v in stats.items():
                row[f"eval/{mode}_{k}"] = v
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


def layer_parameters(model) -> dict[str, list]:
    """The parameters of each layer of a :func:`pomrl.models.make_actor_critic` network, named from its modules:
    ``conv1..convN`` (the trunk's convolutions, in order), ``dense`` (the trunk's linear layer), ``policy`` and
    ``value`` (the heads' linear layers; with ``model.critic: separate`` the value head's are its own trunk's dense
    layer and its output)."""
    from torch import nn

    trunk = model.module[0]
    out = {f"conv{i + 1}": list(m.parameters()) for i, m in enumerate(_modules(trunk, nn.Conv2d))}
    out["dense"] = [p for m in _modules(trunk, nn.Linear) for p in m.parameters()]
    out["policy"] = [p for m in _modules(model.get_policy_head(), nn.Linear) for p in m.parameters()]
    out["value"] = [p for m in _modules(model.get_value_head(), nn.Linear) for p in m.parameters()]
    return out


def _modules(module, cls) -> list:
    return [m for m in module.modules() if isinstance(m, cls)]


def adam_step_sizes(optimizer, layers: Mapping[str, list]) -> dict[str, float]:
    """The size of Adam's last step per layer, in units of lr: the mean over the layer's elements (weights and
    biases together) of ``|m_hat| / (sqrt(v_hat) + eps)``, with the bias-corrected moments
    ``m_hat = exp_avg / (1 - beta1^step)``, ``v_hat = exp_avg_sq / (1 - beta2^step)`` of each parameter's state
    (NaN before the first step). Read from the (shared) optimiser state; costs one pass over the weights."""
    import torch

    group = optimizer.param_groups[0]
    (b1, b2), eps = group["betas"], group["eps"]
    out = {}
    for name, params in layers.items():
        total, n = 0.0, 0
        for p in params:
            st = optimizer.state.get(p, {})
            step = float(st.get("step", 0))
            if step <= 0:
                continue
            m_hat = st["exp_avg"] / (1 - b1**step)
            v_hat = st["exp_avg_sq"] / (1 - b2**step)
            with torch.no_grad():
                total += float((m_hat.abs() / (v_hat.sqrt() + eps)).sum())
            n += p.numel()
        out[name] = total / n if n else math.nan
    return out


class CSVWriter:
    """Append rows to ``path`` (header written only when the file is new or empty); flushed every row.

    A file written by a version with fewer columns (a run resumed after metrics were added) is first rewritten
    with this version's header, its old rows kept and the new columns empty (to a temporary file, then renamed
    over it); a file with a column this version does not write is refused (ValueError, one line)."""

    def __init__(self, path: str | os.PathLike, columns: Iterable[str] = COLUMNS) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:
            with open(self.path, newline="") as f:
                header = next(csv.reader(f), [])
            if header != self.columns:
                if not header or set(header) - set(self.columns):
                    raise ValueError(f"{self.path}: its columns differ from this version's metrics; not appending")
                self._add_columns()
        self.file = open(self.path, "a", newline="")
        self.writer = csv.DictWriter(self.file, fieldnames=self.columns)
        if new:
            self.writer.writeheader()
            self.file.flush()

    def _add_columns(self) -> None:
        """Rewrite the file with this version's columns (old rows kept, new cells empty), atomically."""
        with open(self.path, newline="") as f:
            rows = list(csv.DictReader(f))
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            with open(tmp, "w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=self.columns, restval="")
                writer.writeheader()
                writer.writerows(rows)
        except ValueError:  # a row with more cells than its header: the file is left as it was
            tmp.unlink(missing_ok=True)
            raise ValueError(f"{self.path}: a row has more cells than its header; not appending") from None
        os.replace(tmp, self.path)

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
