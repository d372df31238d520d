"""The workers benchmark (pomrl.a3c.startup_benchmark, ``python -m pomrl.bench --only workers``): the sampler finds
the worker processes of a process tree and their memory, the first-update time comes from the metrics, and a short
real run reports one memory figure per worker."""

import math
import os
import signal
import subprocess
import sys
import time

import pytest

from pomrl.a3c.metrics import read_metrics
from pomrl.a3c.startup_benchmark import TreeSampler, first_update_s, import_floor_mb, measure_startup

# run with no argument: starts a copy of itself with argument "mid", which starts two sleeping leaves, one of them
# named like multiprocessing's resource tracker (the name is built at run time, so only that leaf's command line
# holds it)
_TREE = (
    "import subprocess, sys, time\n"
    "code = sys.argv[-1]\n"
    "if sys.argv[1] == 'top':\n"
    "    kids = [subprocess.Popen([sys.executable, '-c', code, 'mid', code])]\n"
    "else:\n"
    "    tags = ['worker', 'resource' + '_tracker']\n"
    "    kids = [subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(30)', t]) for t in tags]\n"
    "[k.wait() for k in kids]\n"
)


def _wait_for(pred, timeout=20.0):
    t0 = time.monotonic()
    while not pred():
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.05)


def test_the_sampler_counts_the_leaves_as_workers_and_leaves_out_the_resource_tracker():
    top = subprocess.Popen([sys.executable, "-c", _TREE, "top", _TREE])
    try:
        sampler = TreeSampler(root=top.pid, every_s=0.05)

        def whole_tree_seen():
            sampler.sample()
            return len({pid for snap in sampler.samples for pid in snap}) == 3

        _wait_for(whole_tree_seen)
        sampler.sample()
        workers = sampler.workers()
        (mid,) = sampler.parents
        assert mid in sampler.samples[-1] and mid not in workers
        assert len(workers) == 1 and len(sampler.helpers) == 1
        (mem,) = workers.values()
        assert 0 < mem["pss"] <= mem["rss"]
    finally:
        for pid in {pid for snap in sampler.samples for pid in snap}:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        top.kill()
        top.wait()


def test_the_first_update_is_the_first_row_with_frames(tmp_path):
    p = tmp_path / "metrics.csv"
    p.write_text("frames,wall_s\n0,2.0\n0,4.1\n640,6.2\n1280,8.3\n")
    assert first_update_s(read_metrics(p)) == pytest.approx(6.2)
    p.write_text("frames,wall_s\n0,2.0\n")
    assert math.isnan(first_update_s(read_metrics(p)))


def test_the_import_floor_grows_with_each_import():
    steps = import_floor_mb(["pomrl.a3c.worker"])
    assert list(steps) == ["python", "torch", "numba", "torchrl", "preload"]
    rss = [s["rss"] for s in steps.values()]
    assert rss == sorted(rss) and rss[1] > rss[0] + 50  # torch alone is well over 50 MB


def test_a_short_run_reports_each_workers_memory_and_its_first_update():
    got = measure_startup("workers=2", "k=1", "env.num_envs=1", total_frames=600, every_s=0.5)
    workers = got["workers"]
    assert len(workers) == 2, workers
    for mem in workers.values():
        assert 0 < mem["pss"] <= mem["rss"]
    assert 0 < got["first_update_s"] <= got["wall_s"]


def test_the_figures_are_medians_over_the_workers_and_skip_those_gone_from_the_fullest_sample(monkeypatch):
    from pomrl.a3c import startup_benchmark as sb

    workers = {1: {"rss": 400.0, "pss": 150.0}, 2: {"rss": 420.0, "pss": 170.0}, 3: {"rss": 380.0, "pss": math.nan}}
    got = {"first_update_s": 21.0, "workers": workers, "cfg": {"start_method": "forkserver"}, "wall_s": 38.0}
    monkeypatch.setattr(sb, "measure_startup", lambda *shape: got if "allow_oversubscribe=true" in shape else None)
    monkeypatch.setattr(sb, "import_floor_mb", lambda: {"python": {"rss": 8.0}, "preload": {"rss": 380.0}})
    figs = sb.run()
    assert figs["paper_shape_first_update_s"]["value"] == 21.0
    assert figs["worker_rss_mb"]["value"] == 400.0 and "max 420" in figs["worker_rss_mb"]["reference"]
    assert figs["worker_pss_mb"]["value"] == 160.0 and "of the 2 workers" in figs["worker_pss_mb"]["reference"]
    assert figs["import_rss_mb"]["value"] == 380.0
    assert "workers=24 k=3 env.num_envs=1" in figs["paper_shape_first_update_s"]["reference"]
