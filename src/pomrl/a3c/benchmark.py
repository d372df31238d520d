"""Training throughput: ``python -m pomrl.bench --only train``.

``train_frames_per_s``: plain A3C against Static, the paper's network, 2 worker processes (one per core of the
target machine) with the default config (``env.num_envs`` games each, ``algo.t_max`` steps per update).
``train_frames_per_s_k1``: the same with rank 0 a demonstrator (UCT, 75 rollouts). Frames are learner env steps
summed over all games and workers; the rate is taken between the first metrics row after a warm-up and the last
row (worker start-up, imports and numba cache loads excluded). On a shared machine the figures are depressed by
whatever else runs: the load average at the start is part of the reference text.
"""

from __future__ import annotations

import os
import tempfile

from ..a3c.metrics import read_metrics

TARGET_FPS = 5000.0


def _compose(*overrides: str) -> dict:
    from ..config import compose

    return compose("config", overrides)


def measure_fps(seconds: float, *overrides: str, warmup_s: float = 10.0) -> tuple[float, float, dict]:
    """Run a time-limited training with ``overrides``; returns (frames/s after warm-up, frames per worker
    CPU-second over the same rows, config)."""
    from .config import validate_train_config
    from .runner import run_training

    cfg = _compose(
        "total_frames=0",
        f"time_limit_s={seconds + warmup_s}",
        "log_every_s=2",
        "checkpoint_every_s=100000",
        "progress=false",
        "eval_games=0",  # no end-of-run evaluation: only training is timed
        *overrides,
    )
    validate_train_config(cfg)
    with tempfile.TemporaryDirectory(prefix="pomrl-bench-") as d, open(os.devnull, "w") as devnull:
        res = run_training(cfg, d, stream=devnull)
        if res.status != "finished":
            raise RuntimeError(f"benchmark run {res.status}: {res.error}")
        m = read_metrics(os.path.join(d, "metrics.csv"))
    frames, wall, cpu = m["frames"], m["wall_s"], m["cpu_s"]
    start = next((i for i in range(len(frames)) if frames[i] > 0 and wall[i] >= wall[0] + warmup_s), None)
    if start is None or start >= len(frames) - 1:
        start = 0
    df = frames[-1] - frames[start]
    return float(df / max(wall[-1] - wall[start], 1e-9)), float(df / max(cpu[-1] - cpu[start], 1e-9)), cfg


def run(quick: bool = False) -> dict[str, dict]:
    """The train figures (see the module docstring)."""
    seconds = 20.0 if quick else 60.0
    out = {}
    for name, what, overrides in (
        ("train_frames_per_s", "A3C", ("k=0", "algo=a3c")),
        ("train_frames_per_s_k1", "PI-A3C k=1 (75 rollouts)", ("k=1", "rollouts=75")),
    ):
        load = os.getloadavg()[0]
        fps, per_cpu_s, cfg = measure_fps(seconds, *overrides, "workers=2", "opp=static")
        shape = f"2 workers x {cfg['env']['num_envs']} games, t_max {cfg['algo']['t_max']}"
        out[name] = {
            "value": fps,
            "unit": "frames/s",
            "target": f">= {TARGET_FPS:,.0f}" if name == "train_frames_per_s" else None,
            "reference": f"{what} vs Static, {shape}; load avg {load:.1f} at start; "
            f"{2 * per_cpu_s:,.0f} with 2 whole cores (frames per worker CPU-s x 2)",
        }
    return out
