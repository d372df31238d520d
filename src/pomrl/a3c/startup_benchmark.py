"""Many workers, safely (issue 13 item 6): ``python -m pomrl.bench --only workers``.

One short run in the paper's shape (``workers=24 k=3 env.num_envs=1``, 3,000 frames, the default start method)
while a sampler thread reads ``/proc/<pid>/smaps_rollup`` of every process below this one each second:

``paper_shape_first_update_s``: wall seconds from the run's start to its first metrics row with frames (the
first finished update; rows every 2 s, so the figure is rounded up to that).
``worker_rss_mb``: the median over the workers of each worker's peak resident set. Under ``forkserver`` it counts
the pages a worker shares with the fork server (torch, torchrl and numba, imported once there).
``worker_pss_mb``: the median of the workers' proportional set sizes (a shared page counts 1/n in each of its n
processes) in the last sample with every worker alive: the memory each worker adds.
``import_rss_mb``: the resident set of a fresh interpreter that has imported what the fork server preloads
(:data:`pomrl.a3c.runner.FORKSERVER_PRELOAD`) and nothing else: no worker's RSS can be below it.

The workers are the leaves of the process tree (the processes that never had a child of their own), less
multiprocessing's resource tracker.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import statistics
import subprocess
import sys
import threading
import time

#: issue 13 item 6: the paper's shape reaches its first update within 30 s, at most 300 MB resident per worker
TARGETS = {"paper_shape_first_update_s": "<= 30", "worker_rss_mb": "<= 300"}
#: the paper's shape of issue 13 item 6 (24 one-game workers, 3 of them demonstrators)
PAPER_SHAPE = ("workers=24", "k=3", "env.num_envs=1")


def smaps_mb(pid: int) -> dict[str, float] | None:
    """``{"rss": MB, "pss": MB}`` of process ``pid`` from its ``smaps_rollup``, or None once it is gone."""
    out = {}
    try:
        with open(f"/proc/{pid}/smaps_rollup") as f:
            for line in f:
                key, _, rest = line.partition(":")
                if key in ("Rss", "Pss"):
                    out[key.lower()] = int(rest.split()[0]) / 1024
    except (OSError, ValueError, IndexError):
        return None
    return out if len(out) == 2 else None


#: run in a fresh interpreter after :func:`smaps_mb`'s own source: its RSS / PSS after each import step
_IMPORT_STEPS = """
import json, os, sys
steps = {"python": smaps_mb(os.getpid())}
import torch
steps["torch"] = smaps_mb(os.getpid())
import numba
steps["numba"] = smaps_mb(os.getpid())
import torchrl
steps["torchrl"] = smaps_mb(os.getpid())
for name in sys.argv[1:]:
    __import__(name)
steps["preload"] = smaps_mb(os.getpid())
print(json.dumps(steps))
"""


def children_of(root: int) -> dict[int, int]:
    """``{pid: parent pid}`` of every live process below ``root``, read from ``/proc/*/stat``."""
    parent = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        # the command name (field 2) may hold spaces and parentheses: the fields after its last ')' are fixed
        parent[int(entry)] = int(stat.rsplit(")", 1)[1].split()[1])
    below, frontier = {}, {root}
    while frontier:
        nxt = {pid for pid, ppid in parent.items() if ppid in frontier and pid not in below}
        below.update({pid: parent[pid] for pid in nxt})
        frontier = nxt
    return below


def _cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


class TreeSampler:
    """A thread that samples the memory of every process below ``root`` every ``every_s`` seconds.

    :meth:`workers` are the leaves of the tree (the processes never seen with a child), less the resource tracker;
    for each, its peak RSS and its PSS in the fullest sample (the last one with the most workers alive: a shared
    page's share grows as the processes that share it exit, so a peak PSS would count the run's end)."""

    def __init__(self, root: int | None = None, every_s: float = 1.0) -> None:
        self.root = os.getpid() if root is None else root
        self.every_s = every_s
        self.samples: list[dict[int, dict[str, float]]] = []
        self.parents: set[int] = set()
        self.helpers: set[int] = set()
        self._seen: set[int] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def sample(self) -> None:
        snap = {}
        for pid, ppid in children_of(self.root).items():
            if ppid != self.root:
                self.parents.add(ppid)
            if pid not in self._seen:
                self._seen.add(pid)
                if "resource_tracker" in _cmdline(pid):
                    self.helpers.add(pid)
            m = smaps_mb(pid)
            if m is not None:
                snap[pid] = m
        self.samples.append(snap)

    def _loop(self) -> None:
        while not self._stop.is_set():
            self.sample()
            self._stop.wait(self.every_s)

    def __enter__(self) -> TreeSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()

    def workers(self) -> dict[int, dict[str, float]]:
        """Each worker's ``{"rss": peak RSS, "pss": PSS in the fullest sample}`` in MB (PSS nan if the worker was
        not alive in that sample)."""
        pids = {pid for snap in self.samples for pid in snap} - self.parents - self.helpers
        if not pids:
            return {}
        alive = [len(pids & snap.keys()) for snap in self.samples]
        fullest = self.samples[max(i for i, n in enumerate(alive) if n == max(alive))]
        return {
            pid: {
                "rss": max(snap[pid]["rss"] for snap in self.samples if pid in snap),
                "pss": fullest[pid]["pss"] if pid in fullest else float("nan"),
            }
            for pid in sorted(pids)
        }


def import_floor_mb(modules=None) -> dict[str, dict[str, float]]:
    """The RSS / PSS (MB) of a fresh interpreter after each import step: python, torch, numba, torchrl, then
    ``modules`` (default: what the fork server preloads)."""
    from .runner import FORKSERVER_PRELOAD

    names = list(FORKSERVER_PRELOAD if modules is None else modules)
    probe = inspect.getsource(smaps_mb) + _IMPORT_STEPS  # the sampler's own reader, in an interpreter of its own
    out = subprocess.run([sys.executable, "-c", probe, *names], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def first_update_s(m: dict) -> float:
    """The ``wall_s`` of the first row with frames of the metrics ``m`` (:func:`read_metrics`; nan if none)."""
    for frames, wall in zip(m["frames"], m["wall_s"], strict=True):
        if frames > 0:
            return float(wall)
    return float("nan")


def measure_startup(*overrides: str, total_frames: int = 3000, every_s: float = 1.0) -> dict:
    """Run a short training of ``total_frames`` in the shape of ``overrides`` under a :class:`TreeSampler`;
    returns its first-update time, each worker's peak memory, the config and the run's wall time."""
    from .benchmark import bench_config, run_bench_training

    cfg = bench_config(300.0, *overrides, f"total_frames={int(total_frames)}")  # the last value of a key wins
    sampler = TreeSampler(every_s=every_s)
    t0 = time.monotonic()
    m = run_bench_training(cfg, around=sampler)
    wall = time.monotonic() - t0
    return {"first_update_s": first_update_s(m), "workers": sampler.workers(), "cfg": cfg, "wall_s": wall}


def run(quick: bool = False) -> dict[str, dict]:
    """The workers figures (see the module docstring); ``quick`` runs 4 workers instead of 24."""
    shape = ("workers=4", "k=1", "env.num_envs=1") if quick else PAPER_SHAPE
    load = os.getloadavg()[0]
    # the memory guard's estimate (0.5 GB a worker) would refuse 24 workers below 12 GB, where they need ~2.5 GB
    got = measure_startup(*shape, "allow_oversubscribe=true")
    cfg, workers = got["cfg"], got["workers"]
    n = len(workers)
    rss = statistics.median(m["rss"] for m in workers.values()) if workers else float("nan")
    alive = [m["pss"] for m in workers.values() if not math.isnan(m["pss"])]  # the workers of the fullest sample
    pss = statistics.median(alive) if alive else float("nan")
    rss_max = max((m["rss"] for m in workers.values()), default=float("nan"))
    floor = import_floor_mb()
    steps = ", ".join(f"{k} {v['rss']:.0f}" for k, v in floor.items())
    what = f"{' '.join(shape)}, start_method {cfg['start_method']}, {n} workers sampled; load avg {load:.1f} at start"
    return {
        "paper_shape_first_update_s": {
            "value": got["first_update_s"],
            "unit": "s",
            "target": TARGETS["paper_shape_first_update_s"],
            "reference": f"{what}; the whole run {got['wall_s']:.1f} s",
        },
        "worker_rss_mb": {
            "value": rss,
            "unit": "MB",
            "target": TARGETS["worker_rss_mb"],
            "reference": f"median of each worker's peak RSS (max {rss_max:.0f}), shared pages counted in full; {what}",
        },
        "worker_pss_mb": {
            "value": pss,
            "unit": "MB",
            "target": None,
            "reference": f"median PSS of the {len(alive)} workers of the last sample with the most of them alive: "
            "what each worker adds",
        },
        "import_rss_mb": {
            "value": floor["preload"]["rss"],
            "unit": "MB",
            "target": None,
            "reference": f"a fresh interpreter after the fork server's imports, RSS by step: {steps}",
        },
    }
