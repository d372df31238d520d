"""The parent process of a Hogwild run: shared model and optimiser, worker processes, metrics, checkpoints.

:func:`run_training` starts ``workers`` spawned processes (:func:`pomrl.a3c.worker.run_worker`), ranks
``0..k-1`` demonstrators, and then only watches: it drains the workers' queue (episode records and loss terms),
writes one ``metrics.csv`` row every ``log_every_s`` (plus TensorBoard scalars with ``logger=tensorboard``),
shows a tqdm bar (or prints a status line per row when stderr is not a terminal) and writes ``last.pt``
every ``checkpoint_every_s``. It stops on the frame budget (the workers stop themselves), the wall-time
budget, a worker failure (its traceback is printed; never a hang: a worker that dies without a word is noticed
from its exit code) or SIGINT / SIGTERM (the workers ignore SIGINT; the parent raises the stop flag, joins
them and writes the final checkpoint; a second signal terminates them at once).

Evaluation protocol (``eval_games`` > 0): at the end of a run that finished or was interrupted (not one that
failed), and every ``eval_every_s`` while the workers run, the parent plays ``eval_games`` games of the current
weights against the run's own opponent in the run's env mode, for each of ``eval_modes`` (greedy, sample), with
the batched evaluation of :mod:`pomrl.a3c.checkpoint_agent` and ``pomrl.evaluate``'s seed convention
(``eval_seed``; the training games are drawn from SeedSequence-hashed worker seeds, never from it, so the
evaluation boards are unseen). Each evaluation appends an ``eval/...`` row to ``metrics.csv`` and rewrites
``eval.json`` (the latest at the top level, every one under ``history``); the end-of-run evaluation is of the
weights in ``final.pt`` and its ``command`` (``python -m pomrl.evaluate agent=checkpoint ckpt=RUN_DIR ...``)
gives the same numbers.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import os
import queue as queue_mod
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..checkpoint import FINAL, LAST, save_checkpoint
from ..models import make_actor_critic
from .demo_replay import make_demo_replay
from .factories import make_demonstrator, make_worker_env
from .metrics import CSVWriter, Metrics, adam_step_sizes, layer_parameters, metric_columns
from .shared import SharedAdam, make_counters
from .worker import WorkerSpec, run_worker, worker_stream_seeds

METRICS_FILE = "metrics.csv"
EVAL_FILE = "eval.json"
JOIN_TIMEOUT_S = 60.0


@dataclass
class RunResult:
    """How a run ended: ``status`` is finished | interrupted | failed."""

    status: str
    frames: int
    episodes: int
    updates: int
    wall_s: float
    run_dir: Path
    error: str | None = None
    last_row: dict[str, float] | None = None
    evaluation: dict[str, Any] | None = None  # the end-of-run evaluation (eval.json's latest entry), if any
    eval_lines: list[str] | None = None  # its report lines, the greedy ``eval: ...`` contract line last


#: what a worker imports before its first update (torch, tensordict, torchrl, numba, the env, the planner): with
#: ``start_method: forkserver`` the fork server imports them once and every worker is forked from it, so a
#: worker skips the ~6 CPU-seconds of imports that each spawned worker pays (docs/training.md, start-up)
FORKSERVER_PRELOAD = ("pomrl.a3c.worker", "pomrl.a3c.factories", "pomrl.envs", "pomrl.mcts")


def forkserver_preload() -> list[str]:
    """The modules the fork server imports before it forks the workers (:data:`FORKSERVER_PRELOAD`)."""
    return list(FORKSERVER_PRELOAD)


def mp_context(method: str):
    """The multiprocessing context of ``start_method``; ``forkserver`` preloads :func:`forkserver_preload` (a
    no-op when this process's fork server is already running)."""
    ctx = mp.get_context(method)
    if method == "forkserver":
        ctx.set_forkserver_preload(forkserver_preload())
    return ctx


def worker_seeds(seed: int, segment: int, workers: int) -> list[int]:
    """Per-worker seeds derived from the run seed (``SeedSequence(seed, spawn_key=(segment,)).spawn``); segment
    ``n`` is the n-th resume of the run."""
    children = np.random.SeedSequence(seed, spawn_key=(segment,)).spawn(workers)
    return [int(c.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)) for c in children]


class _Signals:
    """Turns SIGINT / SIGTERM into flags while installed (the parent's graceful-stop switch)."""

    def __init__(self) -> None:
        self.count = 0
        self.previous: dict[int, Any] = {}

    def _handler(self, signum, frame) -> None:
        self.count += 1

    def install(self) -> None:
        for s in (signal.SIGINT, signal.SIGTERM):
            self.previous[s] = signal.signal(s, self._handler)

    def restore(self) -> None:
        for s, h in self.previous.items():
            signal.signal(s, h)
        self.previous = {}


def _start_workers(ctx, specs, model, optimizer, counters, queue, lock) -> list:
    """Start the worker processes with SIGINT ignored (spawned children inherit the ignored disposition, so a
    Ctrl-C during their start-up cannot kill them half-way)."""
    prev = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        procs = []
        for spec in specs:
            p = ctx.Process(
                target=run_worker,
                args=(spec, model, optimizer, counters, queue, lock),
                name=f"pomrl-worker-{spec.rank}",
                daemon=True,
            )
            p.start()
            procs.append(p)
        return procs
    finally:
        signal.signal(signal.SIGINT, prev)


def _fmt(v: float, spec: str = ".2f") -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def status_line(row: dict[str, float]) -> str:
    """The one-line progress report printed per log row when there is no progress bar."""
    parts = [
        f"[{row['wall_s']:.0f}s] frames {int(row['frames']):,} ({_fmt(row['fps'], ',.0f')}/s)",
        f"episodes {int(row['episodes']):,}",
        f"train reward {_fmt(row['train/reward_mean'])} win {_fmt(row['train/win_rate'])}"
        f" suicide {_fmt(row['train/suicide_rate'])} kill {_fmt(row['train/kill_rate'])}"
        f" bomb {_fmt(row['train/bomb_rate'], '.3f')}",
    ]
    if not math.isnan(row["demo/frames"]) and row["demo/frames"] > 0:
        parts.append(f"demo reward {_fmt(row['demo/reward_mean'])} imitation {_fmt(row['demo/loss_imitation'], '.3f')}")
    return " | ".join(parts)


def run_training(
    cfg: dict[str, Any],
    run_dir: str | Path,
    *,
    resume_ckpt: dict[str, Any] | None = None,
    env_factory: Callable = make_worker_env,
    demo_factory: Callable = make_demonstrator,
    stream=None,
) -> RunResult:
    """Run (or continue, with ``resume_ckpt``) one A3C / PI-A3C training in ``run_dir``; see the module docstring.

    ``cfg`` is the resolved, validated train config (a plain dict). Returns a :class:`RunResult`.
    """
    stream = stream if stream is not None else sys.stderr
    run_dir = Path(run_dir)
    torch.set_num_threads(1)
    algo = cfg["algo"]
    workers, k = int(cfg["workers"]), int(cfg["k"])

    model = make_actor_critic(cfg["model"])
    start = {"frames": 0, "episodes": 0, "updates": 0, "wall_s": 0.0, "segment": -1, "metrics": {}}
    if resume_ckpt is not None:
        model.load_state_dict(resume_ckpt["model"])
        start.update(resume_ckpt["counters"])
    segment = int(start["segment"]) + 1
    model.share_memory()
    optimizer = SharedAdam(
        model.parameters(), lr=float(algo["lr"]), eps=float(algo["adam_eps"]), weight_decay=float(algo["weight_decay"])
    )
    if resume_ckpt is not None:
        optimizer.load_state_dict(resume_ckpt["optimizer"])
        if "rng" in resume_ckpt and "torch" in resume_ckpt["rng"]:
            torch.set_rng_state(resume_ckpt["rng"]["torch"])

    ctx = mp_context(cfg.get("start_method", "spawn"))
    counters = make_counters(
        ctx, int(start["frames"]), int(start["episodes"]), int(start["updates"]), int(start.get("demo_updates", 0))
    )
    msgs = ctx.Queue()
    lock = ctx.Lock() if algo.get("lock_updates") else None
    seeds = worker_seeds(int(cfg["seed"]), segment, workers)
    replay = make_demo_replay(cfg)  # algo.demo_replay > 0: shared memory, allocated before the workers start
    specs = [
        WorkerSpec(
            rank=r,
            is_demo=r < k,
            seed=seeds[r],
            cfg=cfg,
            env_factory=env_factory,
            demo_factory=demo_factory,
            demo_replay=replay,
        )
        for r in range(workers)
    ]
    eval_games = int(cfg.get("eval_games") or 0)
    eval_seed = int(cfg.get("eval_seed") or 0)
    if eval_games and any(int(s) == eval_seed for w in seeds for s in worker_stream_seeds(w)):  # unseen boards
        raise ValueError(f"eval_seed={eval_seed} is one of this segment's worker stream seeds; pick another")
    layers = layer_parameters(model)
    columns = metric_columns(layers)
    metrics = Metrics(int(cfg["stats_window"]), columns)
    metrics.load_state(start.get("metrics", {}))
    csv_out = CSVWriter(run_dir / METRICS_FILE, columns)

    tb = None
    if cfg["logger"]["backend"] == "tensorboard":
        from torchrl.record.loggers.tensorboard import TensorboardLogger

        tb = TensorboardLogger(exp_name="tb", log_dir=str(run_dir))

    total_frames = int(cfg["total_frames"])
    time_limit = float(cfg["time_limit_s"])
    wall0 = float(start["wall_s"])
    t0 = time.monotonic()

    def wall() -> float:
        return wall0 + time.monotonic() - t0

    def payload() -> dict[str, Any]:
        return {
            "model": model.state_dict(),
            "optimizer": optimizer.state_dict(),
            "counters": {
                "frames": counters.frames.value,
                "episodes": counters.episodes.value,
                "updates": counters.updates.value,
                "demo_updates": counters.demo_updates.value,
                "wall_s": wall(),
                "segment": segment,
                "metrics": metrics.state(),
            },
            "config": cfg,
            "rng": {"torch": torch.get_rng_state(), "seed": int(cfg["seed"]), "segment": segment},
            "kind": "train",
        }

    bar = None
    use_bar = cfg.get("progress", "auto")
    use_bar = bool(stream.isatty()) if use_bar == "auto" else bool(use_bar)
    if use_bar:
        from tqdm import tqdm

        bar = tqdm(
            total=total_frames or None,
            initial=int(start["frames"]),
            unit="frame",
            unit_scale=True,
            file=getattr(stream, "console", stream),  # the bar on the terminal only, not in train.log
            dynamic_ncols=True,
        )

    error: str | None = None
    signals = _Signals()
    signals.install()
    procs = _start_workers(ctx, specs, model, optimizer, counters, msgs, lock)
    print(
        f"pomrl.train: {workers} workers ({k} demonstrators), {cfg['env']['num_envs']} games each, "
        f"opp={cfg['opp']['name']} -> {run_dir}",
        file=stream,
        flush=True,
    )

    ready = 0

    def handle(msg) -> None:
        nonlocal error, ready
        kind, rank, body = msg
        if kind == "ready":
            ready += 1
        elif kind == "update":
            is_demo, frames, logs, records = body
            metrics.add_update(is_demo, frames, logs, records, rank)
        elif kind == "error" and error is None:
            error = f"worker {rank} failed:\n{body}"

    def drain(timeout: float) -> None:
        try:
            handle(msgs.get(timeout=timeout))
            while True:
                handle(msgs.get_nowait())
        except queue_mod.Empty:
            pass

    last = {"t": time.monotonic(), "frames": int(start["frames"])}
    last_row: dict[str, float] | None = None

    def log_row(force: bool = False) -> dict[str, float] | None:
        """Write a metrics row (skipped while no new frames came in, e.g. during start-up) and report."""
        now, frames = time.monotonic(), counters.frames.value
        if frames == last["frames"] and not force:
            if bar is None:
                alive = sum(p.is_alive() for p in procs)
                what = f"{ready}/{workers} ready" if ready < workers else f"{alive} still running"
                print(f"[{wall():.0f}s] no new frames ({what})", file=stream, flush=True)
            return None
        fps = (frames - last["frames"]) / max(now - last["t"], 1e-9)
        last.update(t=now, frames=frames)
        adam = adam_step_sizes(optimizer, layers)
        row = metrics.row(frames, counters.episodes.value, counters.updates.value, wall(), round(fps, 1), adam)
        csv_out.write(row)
        log_tb(row)
        if bar is not None:
            bar.update(frames - bar.n)
            bar.set_postfix_str(
                f"fps {fps:,.0f} reward {_fmt(row['train/reward_mean'])} win {_fmt(row['train/win_rate'])}"
            )
            if getattr(stream, "log", None) is not None:
                print(status_line(row), file=stream.log, flush=True)
        else:
            print(status_line(row), file=stream, flush=True)
        return row

    def log_tb(row: dict[str, float]) -> None:
        if tb is not None:
            for key, v in row.items():
                if key != "frames" and not (isinstance(v, float) and math.isnan(v)):
                    tb.log_scalar(key, v, step=int(row["frames"]))

    history = _read_eval_history(run_dir / EVAL_FILE)

    def evaluate_now(stop: Callable[[], bool], final: bool) -> dict[str, Any] | None:
        """Evaluate the current weights (see the module docstring); write the eval row and eval.json."""
        at = {
            "frames": counters.frames.value,
            "episodes": counters.episodes.value,
            "updates": counters.updates.value,
            "wall_s": round(wall(), 3),
        }
        weights = {k: v.detach().clone() for k, v in model.state_dict().items()}
        entry = run_evaluation(cfg, weights, stop, run_dir if final else None)
        if entry is None:
            return None
        entry = {**at, **entry}
        history.append(entry)
        _write_json(run_dir / EVAL_FILE, {**entry, "history": history})
        row = metrics.eval_row(at, {m: entry[m] for m in entry["modes"]})
        csv_out.write(row)
        log_tb(row)
        return entry

    eval_every = float(cfg.get("eval_every_s") or 0)
    next_eval = time.monotonic() + eval_every
    status = "finished"
    next_log = time.monotonic() + float(cfg["log_every_s"])
    next_ckpt = time.monotonic() + float(cfg["checkpoint_every_s"])
    try:
        while True:
            drain(0.2)
            if error is not None:
                status = "failed"
                break
            if signals.count:
                status = "interrupted"
                break
            if time_limit > 0 and wall() >= time_limit:
                break
            codes = [p.exitcode for p in procs]
            dead = [(r, c) for r, c in enumerate(codes) if c not in (None, 0)]
            if dead:
                drain(1.0)  # the worker's own traceback, if it managed to send it
                r, c = dead[0]
                error = error or f"worker {r} died with exit code {c} (no traceback: killed by a signal?)"
                status = "failed"
                break
            if all(c == 0 for c in codes):
                break
            if total_frames > 0 and counters.frames.value >= total_frames:
                counters.stop.set()  # the budget is spent: workers stop at their next check
            now = time.monotonic()
            if now >= next_log:
                last_row = log_row() or last_row
                next_log = now + float(cfg["log_every_s"])
            elif bar is not None:
                bar.update(counters.frames.value - bar.n)
            if now >= next_ckpt:
                save_checkpoint(run_dir / LAST, payload())
                next_ckpt = now + float(cfg["checkpoint_every_s"])
            if eval_games and eval_every > 0 and now >= next_eval:
                entry = evaluate_now(lambda: signals.count > 0, final=False)  # the workers keep running
                if entry is not None:
                    print(f"[{entry['wall_s']:.0f}s] {eval_summary_line(entry)}", file=stream, flush=True)
                next_eval = time.monotonic() + eval_every
    finally:
        counters.stop.set()
        deadline = time.monotonic() + JOIN_TIMEOUT_S
        seen = signals.count
        while any(p.is_alive() for p in procs) and time.monotonic() < deadline and signals.count <= max(seen, 1):
            drain(0.1)
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(5.0)
            if p.is_alive():
                p.kill()
                p.join(1.0)
        drain(0.01)
        signals.restore()
        if bar is not None:
            bar.update(counters.frames.value - bar.n)
            bar.close()

    if last_row is None or counters.frames.value != last["frames"]:
        last_row = log_row(force=last_row is None)
    save_checkpoint(run_dir / LAST, payload())
    evaluation, eval_lines = None, None
    if status != "failed":
        save_checkpoint(run_dir / FINAL, payload())
        if eval_games:
            evaluation, eval_lines = _final_evaluation(evaluate_now, stream)
    csv_out.close()
    if tb is not None:
        tb.experiment.flush()
    if error is not None:
        print(error.rstrip(), file=stream, flush=True)
        print("pomrl.train: stopped, a worker failed (traceback above); last.pt written", file=stream, flush=True)
    elif status == "interrupted":
        print(f"pomrl.train: interrupted; checkpoint written to {run_dir / LAST}", file=stream, flush=True)
    msgs.close()
    return RunResult(
        status=status,
        frames=counters.frames.value,
        episodes=counters.episodes.value,
        updates=counters.updates.value,
        wall_s=wall(),
        run_dir=run_dir,
        error=error,
        last_row=last_row,
        evaluation=evaluation,
        eval_lines=eval_lines,
    )


def run_evaluation(
    cfg: dict[str, Any], weights: dict[str, torch.Tensor], stop: Callable[[], bool], run_dir: Path | None
) -> dict[str, Any] | None:
    """One evaluation of ``weights`` under the run config ``cfg`` (its ``eval_*`` keys, opponent and env mode):
    the protocol fields and ``{mode: summary}`` per mode (each with ``command``, the ``pomrl.evaluate`` call that
    plays the same games on ``run_dir``'s checkpoint; None for a periodic evaluation, whose weights are not
    kept). None when ``stop()`` interrupted it."""
    from .checkpoint_agent import eval_command, evaluate_weights

    games, seed, modes = int(cfg["eval_games"]), int(cfg.get("eval_seed") or 0), list(cfg["eval_modes"])
    opp, env = cfg["opp"]["name"], cfg["env"]
    sm, tm = env.get("start_mode", "random_corners"), env.get("tie_mode", "paper")
    action_filter = cfg.get("eval_action_filter")  # None: the policy acts with the model's own filter
    model_cfg = cfg["model"] if action_filter is None else {**cfg["model"], "action_filter": action_filter}
    t0 = time.monotonic()
    results = evaluate_weights(weights, model_cfg, opp, games, seed, sm, tm, modes, stop)
    if results is None:
        return None
    for mode, summary in results.items():
        cmd = eval_command(str(run_dir), opp, games, seed, sm, tm, mode, action_filter) if run_dir else None
        summary["command"] = cmd
    return {
        "final": run_dir is not None,
        "checkpoint": FINAL if run_dir is not None else None,
        "opp": opp,
        "games": games,
        "seed": seed,
        "start_mode": sm,
        "tie_mode": tm,
        "modes": modes,
        "action_filter": model_cfg.get("action_filter", "none"),
        **results,
        "eval_s": round(time.monotonic() - t0, 3),
    }


def eval_summary_line(entry: dict[str, Any]) -> str:
    """One line with every mode of an evaluation entry (periodic evaluations' status line)."""
    parts = []
    for mode in entry["modes"]:
        s = entry[mode]
        parts.append(f"{mode} W/L/T {s['W']}/{s['L']}/{s['T']} reward {s['mean_reward']:.3f}")
    return f"eval ({entry['games']} games vs {entry['opp']}, {entry['eval_s']:.0f} s): " + ", ".join(parts)


def eval_lines_of(entry: dict[str, Any]) -> list[str]:
    """The end-of-run report: the other modes first (``eval (sample): ...``), then the contract line ``eval: W/L/T =
    ...`` of the first of ``eval_modes`` (greedy by default; the recipe lists sample first, docs/training.md)."""
    from ..evaluate import last_line

    primary, *others = entry["modes"]
    return [last_line(entry[m], f"eval ({m})") for m in others] + [last_line(entry[primary], "eval")]


def _final_evaluation(evaluate_now, stream) -> tuple[dict[str, Any] | None, list[str] | None]:
    """The end-of-run evaluation with SIGINT / SIGTERM caught: a signal skips it (one line says so)."""
    signals = _Signals()
    signals.install()
    print("pomrl.train: evaluating the final weights (Ctrl-C skips it)", file=stream, flush=True)
    try:
        entry = evaluate_now(lambda: signals.count > 0, final=True)
    finally:
        signals.restore()
    if entry is None:
        print("pomrl.train: evaluation skipped (signal)", file=stream, flush=True)
        return None, None
    return entry, eval_lines_of(entry)


def _read_eval_history(path: Path) -> list[dict[str, Any]]:
    """The earlier evaluations of a resumed run (``eval.json``'s ``history``; none if absent or unreadable)."""
    try:
        return list(json.loads(path.read_text()).get("history", []))
    except (OSError, ValueError, AttributeError):
        return []


def _write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as JSON atomically (temp file + ``os.replace``)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)
