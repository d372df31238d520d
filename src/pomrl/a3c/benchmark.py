"""Training throughput: ``python -m pomrl.bench --only train``.

``train_frames_per_s``: plain A3C against Static, the paper's network, 2 worker processes (one per core of the
target machine) with the default config (``env.num_envs`` games each, ``algo.t_max`` steps per update).
``train_frames_per_s_k1``: the same with rank 0 a demonstrator (UCT, 75 rollouts); ``demo_frames_per_s`` is that
demonstrator worker's own share of it (the ``demo/frames`` column). Frames are learner env steps summed over all
games and workers; the rate is taken between the first metrics row after a warm-up and the last
row (worker start-up, imports and numba cache loads excluded). On a shared machine the figures are depressed by
whatever else runs: the load average at the start is part of the reference text.
"""

from __future__ import annotations

import contextlib
import os
import tempfile

import numpy as np

from ..a3c.metrics import read_metrics

#: issue 13's targets, shown in the bench table's target column
TARGETS = {"train_frames_per_s": ">= 20,000", "train_frames_per_s_k1": ">= 15,000", "demo_frames_per_s": ">= 5,000"}


def bench_config(seconds: float, *overrides: str) -> dict:
    """The validated config of a ``seconds``-long timed training run (no checkpoints, no evaluation)."""
    from ..config import compose
    from .config import validate_train_config

    cfg = compose(
        "config",
        [
            "total_frames=0",
            f"time_limit_s={seconds}",
            "log_every_s=2",
            "checkpoint_every_s=100000",
            "progress=false",
            "eval_games=0",  # no end-of-run evaluation: only training is timed
            *overrides,
        ],
    )
    validate_train_config(cfg)
    return cfg


def run_bench_training(cfg: dict, around=None) -> dict:
    """Run the benchmark config ``cfg`` in a temporary directory, its status lines discarded, inside the context
    manager ``around`` when given (e.g. a memory sampler); returns its metrics (:func:`read_metrics`);
    RuntimeError unless the run finished."""
    from .runner import run_training

    with tempfile.TemporaryDirectory(prefix="pomrl-bench-") as d, open(os.devnull, "w") as devnull:
        with around if around is not None else contextlib.nullcontext():
            res = run_training(cfg, d, stream=devnull)
        if res.status != "finished":
            raise RuntimeError(f"benchmark run {res.status}: {res.error}")
        return read_metrics(os.path.join(d, "metrics.csv"))


def measure_fps(seconds: float, *overrides: str, warmup_s: float = 10.0) -> tuple[float, float, float, dict]:
    """Run a time-limited training with ``overrides``; returns (frames/s after warm-up, frames per worker
    CPU-second over the same rows, the demonstrators' frames/s over the same rows, config)."""
    cfg = bench_config(seconds + warmup_s, *overrides)
    m = run_bench_training(cfg)
    frames, wall, cpu = m["frames"], m["wall_s"], m["cpu_s"]
    start = next((i for i in range(len(frames)) if frames[i] > 0 and wall[i] >= wall[0] + warmup_s), None)
    if start is None or start >= len(frames) - 1:
        start = 0
    df, dt = frames[-1] - frames[start], max(wall[-1] - wall[start], 1e-9)
    demo = m.get("demo/frames")
    ddemo = 0.0 if demo is None else float(np.nan_to_num(demo[-1]) - np.nan_to_num(demo[start]))
    return float(df / dt), float(df / max(cpu[-1] - cpu[start], 1e-9)), ddemo / dt, cfg


def run(quick: bool = False) -> dict[str, dict]:
    """The train figures (see the module docstring)."""
    seconds = 20.0 if quick else 60.0
    out = {}
    for name, what, overrides in (
        ("train_frames_per_s", "A3C", ("k=0", "algo=a3c")),
        ("train_frames_per_s_k1", "PI-A3C k=1 (75 rollouts)", ("k=1", "rollouts=75")),
    ):
        load = os.getloadavg()[0]
        fps, per_cpu_s, demo_fps, cfg = measure_fps(seconds, *overrides, "workers=2", "opp=static")
        shape = f"2 workers x {cfg['env']['num_envs']} games, t_max {cfg['algo']['t_max']}"
        out[name] = {
            "value": fps,
            "unit": "frames/s",
            "target": TARGETS[name],
            "reference": f"{what} vs Static, {shape}; load avg {load:.1f} at start; "
            f"{2 * per_cpu_s:,.0f} with 2 whole cores (frames per worker CPU-s x 2)",
        }
        if cfg["k"] > 0:
            out["demo_frames_per_s"] = {
                "value": demo_fps,
                "unit": "frames/s",
                "target": TARGETS["demo_frames_per_s"],
                "reference": f"the demonstrator worker's own frames in {name}'s run",
            }
    return out
