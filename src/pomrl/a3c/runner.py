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

Checkpoint selection (``eval_select`` = greedy | sample): the periodic evaluations, and one more of the final
weights at the end, play the validation boards of ``eval_select_seed`` instead (``split: select`` in eval.json;
their metrics rows are of those boards); whenever one beats the best mean reward so far in the ``eval_select``
mode, its weights (cloned before it played) are written to ``best.pt`` (a kind ``model`` checkpoint). The end of
the run then evaluates ``final.pt`` on ``eval_seed`` as always and ``best.pt`` on the same boards, which never
took part in the choice; eval.json's ``best`` holds when it was taken, its validation score and that test
evaluation (with the ``pomrl.evaluate`` command on ``best.pt``). A resumed run continues the choice.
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from ..checkpoint import BEST, FINAL, LAST, RUN_COUNTERS, load_checkpoint, save_checkpoint
from ..models import make_actor_critic
from .demo_replay import make_demo_replay
from .factories import make_demonstrator, make_worker_env
from .metrics import CSVWriter, Metrics, adam_step_sizes, layer_parameters, metric_columns
from .shared import SharedAdam, SharedCounters, make_counters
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
    init_ckpt: dict[str, Any] | None = None,
    env_factory: Callable = make_worker_env,
    demo_factory: Callable = make_demonstrator,
    stream=None,
) -> RunResult:
    """Run (or continue, with ``resume_ckpt``) one A3C / PI-A3C training in ``run_dir``; see the module docstring.

    ``cfg`` is the resolved, validated train config (a plain dict). A fresh run with ``cfg["init"]`` set starts
    from that checkpoint's network weights (``init_ckpt``: :func:`pomrl.a3c.config.check_init`'s result when the
    caller has read it already, else it is read here; ignored on a resume, whose weights are the run's own).
    Returns a :class:`RunResult`.
    """
    stream = stream if stream is not None else sys.stderr
    run_dir = Path(run_dir)
    torch.set_num_threads(1)
    if resume_ckpt is None and init_ckpt is None and cfg.get("init"):
        from .config import check_init

        init_ckpt = check_init(cfg["init"], cfg)
    if resume_ckpt is None and init_ckpt is not None:
        print(
            f"pomrl.train: init: the network's weights from {init_ckpt.get('path', cfg.get('init'))} "
            "(every layer it holds, policy and value heads); fresh optimiser and counters",
            file=stream,
            flush=True,
        )
    model, optimizer, start = _make_model(cfg, resume_ckpt, None if resume_ckpt is not None else init_ckpt)
    segment = int(start["segment"]) + 1  # this run is the checkpoint's next segment (0 for a fresh run)
    pool = _make_pool(cfg, start, segment, env_factory, demo_factory)
    sinks = _make_sinks(cfg, run_dir, model, start)
    wall = _WallClock(float(start["wall_s"]))
    bar = _make_bar(cfg, stream, int(start["frames"]))
    run = _Run(cfg, run_dir, stream, model, optimizer, pool, sinks, wall, bar, segment, start)

    signals = _Signals()
    signals.install()
    run.start_workers()
    try:
        run.watch(signals)
    finally:
        run.stop_workers(signals)
    return run.finish()


def _make_model(
    cfg: dict[str, Any], resume_ckpt: dict[str, Any] | None, init_ckpt: dict[str, Any] | None = None
) -> tuple[nn.Module, SharedAdam, dict]:
    """The shared model and its shared Adam, restored from ``resume_ckpt`` (weights, optimiser state, the parent's
    torch RNG state) when given, else with ``init_ckpt``'s weights (``init=``: only the network; a fresh Adam),
    and the counters the run starts from (zeros, or the resumed checkpoint's)."""
    algo = cfg["algo"]
    # the config's sizes, as checkpoint loading builds it (the parent builds no env: an env factory that fails
    # fails in a worker, with its traceback); each worker sizes its copy from its env's specs and checks it
    model = make_actor_critic(cfg["model"])
    start = {"frames": 0, "episodes": 0, "updates": 0, "wall_s": 0.0, "segment": -1, "metrics": {}}
    if resume_ckpt is not None:
        model.load_state_dict(resume_ckpt["model"])
        start.update(resume_ckpt["counters"])
    elif init_ckpt is not None:
        model.load_state_dict(init_ckpt["model"])
    model.share_memory()
    optimizer = SharedAdam(
        model.parameters(), lr=float(algo["lr"]), eps=float(algo["adam_eps"]), weight_decay=float(algo["weight_decay"])
    )
    if resume_ckpt is not None:
        optimizer.load_state_dict(resume_ckpt["optimizer"])
        if "rng" in resume_ckpt and "torch" in resume_ckpt["rng"]:
            torch.set_rng_state(resume_ckpt["rng"]["torch"])
    return model, optimizer, start


@dataclass
class _Pool:
    """The workers' shared objects and specs; ``procs`` once :func:`_start_workers` started them."""

    ctx: Any
    specs: list[WorkerSpec]
    counters: SharedCounters
    queue: Any
    lock: Any
    procs: list = field(default_factory=list)


def _make_pool(
    cfg: dict[str, Any], start: dict[str, Any], segment: int, env_factory: Callable, demo_factory: Callable
) -> _Pool:
    """The shared counters (from ``start``), message queue, optional update lock, demonstration replay and one
    :class:`WorkerSpec` per worker (seeds of ``segment``, :func:`worker_seeds`); refuses an ``eval_seed`` (or
    ``eval_select_seed``) that is one of the workers' stream seeds (the evaluation boards must be unseen)."""
    workers, k = int(cfg["workers"]), int(cfg["k"])
    ctx = mp_context(cfg.get("start_method", "spawn"))
    counters = make_counters(
        ctx, int(start["frames"]), int(start["episodes"]), int(start["updates"]), int(start.get("demo_updates", 0))
    )
    msgs = ctx.Queue()
    lock = ctx.Lock() if cfg["algo"].get("lock_updates") else None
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
    eval_seeds = {"eval_seed": int(cfg.get("eval_seed") or 0)}
    if (cfg.get("eval_select") or "none") != "none":
        eval_seeds["eval_select_seed"] = int(cfg["eval_select_seed"])
    streams = {int(s) for w in seeds for s in worker_stream_seeds(w)}
    for key, eval_seed in eval_seeds.items():
        if int(cfg.get("eval_games") or 0) and eval_seed in streams:
            raise ValueError(f"{key}={eval_seed} is one of this segment's worker stream seeds; pick another")
    return _Pool(ctx, specs, counters, msgs, lock)


@dataclass
class _Sinks:
    """Where the run's rows go: the rolling :class:`Metrics`, ``metrics.csv`` and (``logger=tensorboard``) the
    TensorBoard logger; ``layers``: the model's layers whose Adam step sizes the rows carry."""

    layers: dict[str, list]
    metrics: Metrics
    csv: CSVWriter
    tb: Any | None


def _make_sinks(cfg: dict[str, Any], run_dir: Path, model: nn.Module, start: dict[str, Any]) -> _Sinks:
    """The metrics (their rolling windows restored from ``start``), ``metrics.csv`` and the optional TensorBoard
    logger of ``run_dir``."""
    layers = layer_parameters(model)
    columns = metric_columns(layers)
    metrics = Metrics(int(cfg["stats_window"]), columns)
    metrics.load_state(start.get("metrics", {}))
    csv_out = CSVWriter(run_dir / METRICS_FILE, columns)
    tb = None
    if cfg["logger"]["backend"] == "tensorboard":
        from torchrl.record.loggers.tensorboard import TensorboardLogger

        tb = TensorboardLogger(exp_name="tb", log_dir=str(run_dir))
    return _Sinks(layers, metrics, csv_out, tb)


class _WallClock:
    """The run's wall seconds: ``offset`` (the earlier segments' total) plus the time since it was made."""

    def __init__(self, offset: float) -> None:
        self.offset = offset
        self.t0 = time.monotonic()

    def __call__(self) -> float:
        return self.offset + time.monotonic() - self.t0


def _make_bar(cfg: dict[str, Any], stream, initial_frames: int):
    """The tqdm progress bar (``progress``: auto = when ``stream`` is a terminal), or None."""
    use_bar = cfg.get("progress", "auto")
    use_bar = bool(stream.isatty()) if use_bar == "auto" else bool(use_bar)
    if not use_bar:
        return None
    from tqdm import tqdm

    total_frames = int(cfg["total_frames"])
    return tqdm(
        total=total_frames or None,
        initial=initial_frames,
        unit="frame",
        unit_scale=True,
        file=getattr(stream, "console", stream),  # the bar on the terminal only, not in train.log
        dynamic_ncols=True,
    )


class _Run:
    """The parent's state while the workers run: the shared model and optimiser, the worker pool, the sinks, the
    clock; the steps of :func:`run_training` (start, watch, stop the workers, finish) are its methods."""

    def __init__(
        self,
        cfg: dict[str, Any],
        run_dir: Path,
        stream,
        model: nn.Module,
        optimizer: SharedAdam,
        pool: _Pool,
        sinks: _Sinks,
        wall: _WallClock,
        bar,
        segment: int,
        start: dict[str, Any],
    ) -> None:
        self.cfg, self.run_dir, self.stream = cfg, run_dir, stream
        self.model, self.optimizer, self.pool, self.sinks = model, optimizer, pool, sinks
        self.counters = pool.counters
        self.wall, self.bar, self.segment = wall, bar, segment
        self.total_frames = int(cfg["total_frames"])
        self.time_limit = float(cfg["time_limit_s"])
        self.eval_games = int(cfg.get("eval_games") or 0)
        self.start_frames = int(start["frames"])
        saved = _read_eval_json(run_dir / EVAL_FILE)  # a resumed run's eval.json ({} when none)
        self.history = list(saved.get("history", []))  # its earlier evaluations
        self.select = str(cfg.get("eval_select") or "none")  # the mode whose validation score picks best.pt
        self.best = _saved_best(saved, run_dir, cfg) if self.select != "none" else None  # its choice so far
        self.status = "finished"
        self.error: str | None = None
        self.ready = 0  # workers that reported ready
        self.last = {"t": time.monotonic(), "frames": self.start_frames}  # the previous metrics row's time and frames
        self.last_row: dict[str, float] | None = None

    # ---- the steps of run_training ----
    def start_workers(self) -> None:
        """Start the worker processes and announce the run."""
        p, cfg = self.pool, self.cfg
        p.procs = _start_workers(p.ctx, p.specs, self.model, self.optimizer, p.counters, p.queue, p.lock)
        print(
            f"pomrl.train: {len(p.specs)} workers ({int(cfg['k'])} demonstrators), {cfg['env']['num_envs']} games "
            f"each, opp={cfg['opp']['name']} -> {self.run_dir}",
            file=self.stream,
            flush=True,
        )
        self.last = {"t": time.monotonic(), "frames": self.start_frames}

    def watch(self, signals: _Signals) -> None:
        """The main loop: drain the workers' messages until a stop condition (:meth:`_stop_status`); on the way,
        raise the stop flag once the frame budget is spent, and write the metrics rows, ``last.pt`` and the periodic
        evaluations on their schedules."""
        cfg = self.cfg
        log_every, ckpt_every = float(cfg["log_every_s"]), float(cfg["checkpoint_every_s"])
        eval_every = float(cfg.get("eval_every_s") or 0)
        next_eval = time.monotonic() + eval_every
        next_log = time.monotonic() + log_every
        next_ckpt = time.monotonic() + ckpt_every
        while True:
            self.drain(0.2)
            status = self._stop_status(signals)
            if status is not None:
                self.status = status
                return
            if self.total_frames > 0 and self.counters.frames.value >= self.total_frames:
                self.counters.stop.set()  # the budget is spent: workers stop at their next check
            now = time.monotonic()
            if now >= next_log:
                self.last_row = self.log_row() or self.last_row
                next_log = now + log_every
            elif self.bar is not None:
                self.bar.update(self.counters.frames.value - self.bar.n)
            if now >= next_ckpt:
                save_checkpoint(self.run_dir / LAST, self.payload())
                next_ckpt = now + ckpt_every
            if self.eval_games and eval_every > 0 and now >= next_eval:
                split = "test" if self.select == "none" else "select"
                entry = self.evaluate_now(lambda: signals.count > 0, final=False, split=split)  # workers keep running
                if entry is not None:
                    print(f"[{entry['wall_s']:.0f}s] {eval_summary_line(entry)}", file=self.stream, flush=True)
                next_eval = time.monotonic() + eval_every

    def stop_workers(self, signals: _Signals) -> None:
        """Raise the stop flag and join the workers (draining their messages) for up to :data:`JOIN_TIMEOUT_S`
        (a second signal cuts it short), then terminate / kill any left; restore the signal handlers."""
        procs = self.pool.procs
        self.counters.stop.set()
        deadline = time.monotonic() + JOIN_TIMEOUT_S
        seen = signals.count
        while any(p.is_alive() for p in procs) and time.monotonic() < deadline and signals.count <= max(seen, 1):
            self.drain(0.1)
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(5.0)
            if p.is_alive():
                p.kill()
                p.join(1.0)
        self.drain(0.01)
        signals.restore()
        if self.bar is not None:
            self.bar.update(self.counters.frames.value - self.bar.n)
            self.bar.close()

    def finish(self) -> RunResult:
        """The last metrics row, ``last.pt``; unless a worker failed, ``final.pt`` and the end-of-run evaluation;
        close the sinks, report how the run stopped."""
        counters, stream, run_dir = self.counters, self.stream, self.run_dir
        if self.last_row is None or counters.frames.value != self.last["frames"]:
            self.last_row = self.log_row(force=self.last_row is None)
        save_checkpoint(run_dir / LAST, self.payload())
        evaluation, eval_lines = None, None
        if self.status != "failed":
            save_checkpoint(run_dir / FINAL, self.payload())
            if self.eval_games:
                evaluation, eval_lines = _final_evaluation(self.evaluate_final, stream)
        self.sinks.csv.close()
        if self.sinks.tb is not None:
            self.sinks.tb.experiment.flush()
        if self.error is not None:
            print(self.error.rstrip(), file=stream, flush=True)
            print("pomrl.train: stopped, a worker failed (traceback above); last.pt written", file=stream, flush=True)
        elif self.status == "interrupted":
            print(f"pomrl.train: interrupted; checkpoint written to {run_dir / LAST}", file=stream, flush=True)
        self.pool.queue.close()
        return RunResult(
            status=self.status,
            frames=counters.frames.value,
            episodes=counters.episodes.value,
            updates=counters.updates.value,
            wall_s=self.wall(),
            run_dir=run_dir,
            error=self.error,
            last_row=self.last_row,
            evaluation=evaluation,
            eval_lines=eval_lines,
        )

    # ---- what the steps do ----
    def _stop_status(self, signals: _Signals) -> str | None:
        """How the run ends now (failed | interrupted | finished), or None while it goes on: a worker's error, a
        signal, the time limit, a worker dead without a word (its exit code), or every worker done."""
        if self.error is not None:
            return "failed"
        if signals.count:
            return "interrupted"
        if self.time_limit > 0 and self.wall() >= self.time_limit:
            return "finished"
        codes = [p.exitcode for p in self.pool.procs]
        dead = [(r, c) for r, c in enumerate(codes) if c not in (None, 0)]
        if dead:
            self.drain(1.0)  # the worker's own traceback, if it managed to send it
            r, c = dead[0]
            self.error = self.error or f"worker {r} died with exit code {c} (no traceback: killed by a signal?)"
            return "failed"
        if all(c == 0 for c in codes):
            return "finished"
        return None

    def handle(self, msg) -> None:
        """One worker message: ready, an update (episode records and loss terms), or an error (the first kept)."""
        kind, rank, body = msg
        if kind == "ready":
            self.ready += 1
        elif kind == "update":
            is_demo, frames, logs, records = body
            self.sinks.metrics.add_update(is_demo, frames, logs, records, rank)
        elif kind == "error" and self.error is None:
            self.error = f"worker {rank} failed:\n{body}"

    def drain(self, timeout: float) -> None:
        """Handle the queued messages, waiting up to ``timeout`` for the first."""
        msgs = self.pool.queue
        try:
            self.handle(msgs.get(timeout=timeout))
            while True:
                self.handle(msgs.get_nowait())
        except queue_mod.Empty:
            pass

    def payload(self) -> dict[str, Any]:
        """The checkpoint of the run as it stands (``last.pt`` / ``final.pt``)."""
        counters, cfg = self.counters, self.cfg
        return {
            "model": self.model.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "counters": {
                "frames": counters.frames.value,
                "episodes": counters.episodes.value,
                "updates": counters.updates.value,
                "demo_updates": counters.demo_updates.value,
                "wall_s": self.wall(),
                "segment": self.segment,
                "metrics": self.sinks.metrics.state(),
            },
            "config": cfg,
            "rng": {"torch": torch.get_rng_state(), "seed": int(cfg["seed"]), "segment": self.segment},
            "kind": "train",
        }

    def log_row(self, force: bool = False) -> dict[str, float] | None:
        """Write a metrics row (skipped while no new frames came in, e.g. during start-up) and report."""
        counters, stream, bar = self.counters, self.stream, self.bar
        now, frames = time.monotonic(), counters.frames.value
        if frames == self.last["frames"] and not force:
            if bar is None:
                workers, procs = len(self.pool.specs), self.pool.procs
                alive = sum(p.is_alive() for p in procs)
                what = f"{self.ready}/{workers} ready" if self.ready < workers else f"{alive} still running"
                print(f"[{self.wall():.0f}s] no new frames ({what})", file=stream, flush=True)
            return None
        fps = (frames - self.last["frames"]) / max(now - self.last["t"], 1e-9)
        self.last.update(t=now, frames=frames)
        adam = adam_step_sizes(self.optimizer, self.sinks.layers)
        row = self.sinks.metrics.row(
            frames, counters.episodes.value, counters.updates.value, self.wall(), round(fps, 1), adam
        )
        self.sinks.csv.write(row)
        self.log_tb(row)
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

    def log_tb(self, row: dict[str, float]) -> None:
        """The row's numeric entries as TensorBoard scalars at its frame count (with ``logger=tensorboard``)."""
        if self.sinks.tb is not None:
            for key, v in row.items():
                if key != "frames" and not (isinstance(v, float) and math.isnan(v)):
                    self.sinks.tb.log_scalar(key, v, step=int(row["frames"]))

    def evaluate_now(self, stop: Callable[[], bool], final: bool, split: str = "test") -> dict[str, Any] | None:
        """Evaluate the current weights (see the module docstring) on the test boards (``eval_seed``) or, with
        ``split="select"``, on the validation boards (``eval_select_seed``) as a candidate for ``best.pt``; write
        the eval row and eval.json."""
        counters = self.counters
        at = {
            "frames": counters.frames.value,
            "episodes": counters.episodes.value,
            "updates": counters.updates.value,
            "wall_s": round(self.wall(), 3),
        }
        weights = {k: v.detach().clone() for k, v in self.model.state_dict().items()}
        entry = run_evaluation(self.cfg, weights, stop, self.run_dir if final else None, split=split)
        if entry is None:
            return None
        entry = {**at, **entry}
        self.history.append(entry)
        if split == "select":
            self.consider_best(entry, weights)
        self.write_eval_json(entry)
        row = self.sinks.metrics.eval_row(at, {m: entry[m] for m in entry["modes"]})
        self.sinks.csv.write(row)
        self.log_tb(row)
        return entry

    def consider_best(self, entry: dict[str, Any], weights: dict[str, torch.Tensor]) -> None:
        """Keep ``weights`` as ``best.pt`` when the validation ``entry`` beats the best score so far (ties keep the
        earlier weights)."""
        score = float(entry[self.select]["mean_reward"])
        if self.best is not None and score <= self.best["select"]["mean_reward"]:
            return
        at = {k: entry[k] for k in RUN_COUNTERS}
        save_checkpoint(self.run_dir / BEST, {"kind": "model", "model": weights, "config": self.cfg, "counters": at})
        select = {"mode": self.select, "seed": entry["seed"], "games": entry["games"], "mean_reward": score}
        self.best = {"checkpoint": BEST, **at, "select": select}

    def write_eval_json(self, entry: dict[str, Any]) -> None:
        """eval.json: the latest evaluation at the top level, every one under ``history``, the choice of
        ``best.pt`` (if any) under ``best``."""
        best = {"best": self.best} if self.best is not None else {}
        _write_json(self.run_dir / EVAL_FILE, {**entry, "history": self.history, **best})

    def evaluate_final(self, stop: Callable[[], bool]) -> dict[str, Any] | None:
        """The end-of-run evaluation: ``final.pt`` on the test boards; with ``eval_select``, first the final
        weights on the validation boards (the last candidate), and after, ``best.pt`` on the test boards (into
        eval.json's ``best.test``). Returns the final weights' entry with ``best`` added; None when stopped."""
        if self.select != "none" and self.evaluate_now(stop, final=False, split="select") is None:
            return None
        entry = self.evaluate_now(stop, final=True)
        if entry is None or self.best is None:
            return entry
        weights = load_checkpoint(self.run_dir / BEST, kinds=("model",))["model"]
        test = run_evaluation(self.cfg, weights, stop, self.run_dir, checkpoint=BEST)
        if test is None:
            return entry
        self.best = {**self.best, "test": test}
        self.write_eval_json(entry)
        return {**entry, "best": self.best}


def run_evaluation(
    cfg: dict[str, Any],
    weights: dict[str, torch.Tensor],
    stop: Callable[[], bool],
    run_dir: Path | None,
    split: str = "test",
    checkpoint: str = FINAL,
) -> dict[str, Any] | None:
    """One evaluation of ``weights`` under the run config ``cfg`` (its ``eval_*`` keys, opponent and env mode):
    the protocol fields and ``{mode: summary}`` per mode (each with ``command``, the ``pomrl.evaluate`` call that
    plays the same games on ``run_dir``'s ``checkpoint``; None for a periodic evaluation, whose weights are not
    kept). ``split``: test (the games of ``eval_seed``) | select (the validation boards of ``eval_select``, seed
    ``eval_select_seed``). None when ``stop()`` interrupted it."""
    from .checkpoint_agent import eval_command, evaluate_weights

    seed = int(cfg["eval_select_seed"]) if split == "select" else int(cfg.get("eval_seed") or 0)
    games, modes = int(cfg["eval_games"]), list(cfg["eval_modes"])
    opp, env = cfg["opp"]["name"], cfg["env"]
    sm, tm = env.get("start_mode", "random_corners"), env.get("tie_mode", "paper")
    action_filter = cfg.get("eval_action_filter")  # None: the policy acts with the model's own filter
    model_cfg = cfg["model"] if action_filter is None else {**cfg["model"], "action_filter": action_filter}
    head = cfg.get("eval_head", "policy")
    if head == "student":  # the student head plays, without any filter
        from ..models.actor_critic import student_as_policy

        weights, model_cfg = student_as_policy(weights, model_cfg)
        action_filter = None
    t0 = time.monotonic()
    results = evaluate_weights(weights, model_cfg, opp, games, seed, sm, tm, modes, stop)
    if results is None:
        return None
    ckpt = None if run_dir is None else str(run_dir) if checkpoint == FINAL else str(run_dir / checkpoint)
    for mode, summary in results.items():
        summary["command"] = eval_command(ckpt, opp, games, seed, sm, tm, mode, action_filter, head) if ckpt else None
    return {
        "final": run_dir is not None and checkpoint == FINAL,
        "checkpoint": checkpoint if run_dir is not None else None,
        "opp": opp,
        "games": games,
        "seed": seed,
        "split": split,
        "start_mode": sm,
        "tie_mode": tm,
        "modes": modes,
        "action_filter": model_cfg.get("action_filter", "none"),
        "head": head,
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
    """The end-of-run report: with ``eval_select``, ``best.pt``'s test evaluation first (``eval best.pt (greedy,
    frame N): ...``), then the other modes (``eval (sample): ...``), then the contract line ``eval: W/L/T = ...``
    of the first of ``eval_modes`` (greedy by default; the recipe lists sample first, docs/training.md)."""
    from ..agents.arena import last_line

    primary, *others = entry["modes"]
    best = entry.get("best") or {}
    test = best.get("test")
    at = f"frame {best.get('frames', 0):,}"
    lines = [last_line(test[m], f"eval best.pt ({m}, {at})") for m in test["modes"]] if test else []
    return lines + [last_line(entry[m], f"eval ({m})") for m in others] + [last_line(entry[primary], "eval")]


def _final_evaluation(evaluate_final, stream) -> tuple[dict[str, Any] | None, list[str] | None]:
    """The end-of-run evaluation (``evaluate_final(stop)``) with SIGINT / SIGTERM caught: a signal skips it (one
    line says so)."""
    signals = _Signals()
    signals.install()
    print("pomrl.train: evaluating the final weights (Ctrl-C skips it)", file=stream, flush=True)
    try:
        entry = evaluate_final(lambda: signals.count > 0)
    finally:
        signals.restore()
    if entry is None:
        print("pomrl.train: evaluation skipped (signal)", file=stream, flush=True)
        return None, None
    return entry, eval_lines_of(entry)


def _saved_best(saved: dict[str, Any], run_dir: Path, cfg: dict[str, Any]) -> dict[str, Any] | None:
    """A resumed run's choice of ``best.pt`` so far (``saved``, its eval.json: ``best``, without its test
    evaluation, which the end of this segment redoes); None when absent, its ``best.pt`` is gone, or it was chosen
    by another mode, seed or number of games than ``cfg``'s (its score would not compare)."""
    best = saved.get("best")
    if not isinstance(best, dict) or not (run_dir / BEST).is_file():
        return None
    now = {"mode": cfg["eval_select"], "seed": int(cfg["eval_select_seed"]), "games": int(cfg["eval_games"])}
    if {k: (best.get("select") or {}).get(k) for k in now} != now:
        return None
    return {k: v for k, v in best.items() if k != "test"}


def _read_eval_json(path: Path) -> dict[str, Any]:
    """A resumed run's ``eval.json`` (its ``history`` and ``best``); {} if absent, unreadable or not an object."""
    try:
        saved = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return saved if isinstance(saved, dict) else {}


def _write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as JSON atomically (temp file + ``os.replace``)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)
