"""A run killed with SIGKILL resumes from its last checkpoint with no corrupted file (issue 8), and a two-cell,
one-seed sweep runs through the local (submitit) launcher and produces a plot (issue 7)."""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

from train_helpers import TINY, train_cli

from pomrl.a3c.metrics import read_metrics
from pomrl.checkpoint import load_checkpoint
from pomrl.config import AUTO, compose
from pomrl.ship import resume_commands

REPO = Path(__file__).resolve().parents[2]


def test_sigkill_mid_run_then_resume(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pomrl.train",
            *TINY,
            "k=0",
            "total_frames=0",
            "time_limit_s=600",
            "checkpoint_every_s=1",
            f"hydra.run.dir={run}",
        ],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 120
        frames = 0
        while time.monotonic() < deadline:
            if (run / "last.pt").exists():
                try:
                    frames = load_checkpoint(run / "last.pt")["counters"]["frames"]
                except ValueError:
                    pass  # the file is being replaced right now: os.replace makes that atomic for readers
                if frames > 0:
                    break
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.3)
        assert frames > 0
        time.sleep(1.5)  # let it be killed in the middle of ordinary work, a checkpoint possibly being written
        os.killpg(proc.pid, signal.SIGKILL)  # the parent and its workers, with no chance to clean up
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    ck = load_checkpoint(run / "last.pt")  # never a half-written file
    assert ck["counters"]["frames"] >= frames and not (run / "final.pt").exists()
    assert not [p.name for p in run.iterdir() if p.name.startswith(".") or p.suffix == ".tmp"]
    killed_at = ck["counters"]["frames"]
    p = train_cli([*TINY, "k=0", f"total_frames={killed_at + 1500}", f"resume={run}"], tmp_path)
    assert p.returncode == 0, p.stderr
    ck2 = load_checkpoint(run / "final.pt")
    assert ck2["counters"]["frames"] >= killed_at + 1500 and ck2["counters"]["segment"] == 1
    m = read_metrics(run / "metrics.csv")
    assert m["frames"][-1] >= killed_at + 1500


def test_two_cell_sweep_through_the_local_launcher_makes_a_plot(tmp_path):
    sweep = tmp_path / "sweep"
    args = [
        "-m",
        "+experiment=fig3a",
        "variant=a3c,pi_a3c_r75",
        "seed=0",
        "hydra/launcher=local",
        "time_limit_s=0",
        "total_frames=1500",
        "workers=2",
        "env.num_envs=4",
        "rollouts=4",
        "algo.t_max=5",
        "log_every_s=1",
        "eval_games=2",
        f"hydra.sweep.dir={sweep}",
    ]
    p = subprocess.run(
        [sys.executable, "-m", "pomrl.train", *args], cwd=REPO, capture_output=True, text=True, timeout=600
    )
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    cells = sorted(d.name for d in sweep.glob("cell=*"))
    # one folder per cell (named by the cell's overrides, the seed excluded), then one per seed
    assert len(cells) == 2 and cells[0].endswith("variant=a3c") and cells[1].endswith("variant=pi_a3c_r75")
    for c in cells:
        run = sweep / c / "seed=0"
        assert {"config.yaml", "metrics.csv", "train.log", "final.pt", "eval.json"} <= {f.name for f in run.iterdir()}
        # the header names the command that runs this cell alone (its own variant, not the sweep's list)
        header = (run / "config.yaml").read_text().splitlines()[0]
        variant = c.split("variant=")[1]
        assert header.startswith("# pomrl.train config (resolved); command: python -m pomrl.train ")
        assert f"variant={variant} " in header + " " and "a3c,pi_a3c_r75" not in header and "hydra.mode=RUN" in header
    q = subprocess.run([sys.executable, "-m", "pomrl.plot", f"run={sweep}"], capture_output=True, text=True)
    assert q.returncode == 0, q.stderr
    assert (sweep / "plots" / "curves.png").stat().st_size > 10_000
    assert "variant=a3c | 1 |" in q.stdout and "variant=pi_a3c_r75 | 1 |" in q.stdout

    # make sweep EXP=... RESUME=<sweep dir>: finished runs are skipped and left as they are ...
    runs = [sweep / c / "seed=0" for c in cells]
    before = [(r / "metrics.csv").read_bytes() for r in runs]
    again = [a for a in args if a != "hydra/launcher=local"] + ["resume=auto"]
    p = subprocess.run(
        [sys.executable, "-m", "pomrl.train", *again], cwd=REPO, capture_output=True, text=True, timeout=600
    )
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert p.stderr.count("skipping") == 2 and "its budget is spent" in p.stderr
    assert [(r / "metrics.csv").read_bytes() for r in runs] == before
    # ... and with a larger budget every run continues from its checkpoint (counters go on)
    more = [a if not a.startswith("total_frames=") else "total_frames=3000" for a in again]
    p = subprocess.run(
        [sys.executable, "-m", "pomrl.train", *more], cwd=REPO, capture_output=True, text=True, timeout=600
    )
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    for r in runs:
        frames = read_metrics(r / "metrics.csv")["frames"]
        assert frames[-1] >= 3000 and load_checkpoint(r / "last.pt")["counters"]["segment"] == 1
        # the continuation's command, as a model card's resume_commands keeps it, names the run it continues
        # (``resume=auto`` alone would start a fresh run), in quotes Hydra parses back to that directory
        [cmd] = resume_commands(r)
        job = shlex.split(cmd)[3:]
        assert f"resume={AUTO}" not in job and job[-1] == "hydra.mode=RUN"
        assert Path(compose("config", [a for a in job if not a.startswith("hydra.")])["resume"]) == r
