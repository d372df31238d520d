"""Multi-process runs: a tiny PI-A3C run writes its CSV, checkpoints and evaluation (eval.json, equal to
``python -m pomrl.evaluate`` on the run dir), ships as a model, a resume continues it, a failing worker stops
the run with its traceback, SIGINT stops it cleanly with a checkpoint and an evaluation."""

from __future__ import annotations

import csv
import json
import os
import shlex
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from train_helpers import TINY, compose_cfg, failing_env_factory, train_cli

from pomrl.a3c.metrics import COLUMNS, read_metrics
from pomrl.checkpoint import load_checkpoint
from pomrl.evaluate import last_line


def csv_rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """One tiny PI-A3C run (2 workers, rank 0 a demonstrator) to 2,000 frames, evaluated on 8 games per policy
    mode at the end; returns its directory."""
    root = tmp_path_factory.mktemp("tiny")
    run = root / "run"
    p = train_cli([*TINY, "total_frames=2000", "eval_games=8", f"hydra.run.dir={run}"], root, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "pomrl.train: finished" in p.stderr
    (run / "stderr.txt").write_text(p.stderr)
    return run


def training_rows(m):
    """The rows written by the training loop (evaluation rows have no fps)."""
    return np.isfinite(m["fps"])


@pytest.mark.slow
def test_tiny_run_writes_metrics_and_checkpoints(tiny_run):
    run = tiny_run
    assert (run / "config.yaml").is_file()
    log = (run / "train.log").read_text()  # the run's own log holds the status lines and the final line
    assert "frames" in log and "pomrl.train: finished" in log
    rows = csv_rows(run / "metrics.csv")
    assert rows[0] == COLUMNS and len(rows) >= 2
    m = read_metrics(run / "metrics.csv")
    assert m["frames"][-1] >= 2000
    assert m["train/frames"][-1] > 0 and m["demo/frames"][-1] > 0  # both kinds of worker pushed updates
    assert m["train/frames"][-1] + m["demo/frames"][-1] == m["frames"][-1]
    assert m["train/episodes"][-1] > 0  # random play against Static ends games quickly (suicides)
    tr = training_rows(m)
    assert (m["train/win_rate"] + m["train/loss_rate"] + m["train/tie_rate"])[tr][-1] == pytest.approx(1.0)
    assert 0 <= m["train/kill_rate"][tr][-1] <= m["train/win_rate"][tr][-1] + m["train/tie_rate"][tr][-1]
    # the bomb rate is over the actions since the previous row: the last interval can be short, so over all rows
    assert 0 < np.nanmean(m["train/bomb_rate"][tr]) < 1 and 0 < m["demo/policy_bomb_prob"][tr][-1] < 1
    # terminal rewards in [-1, 1]: the discounted return is the final reward shrunk by gamma^(T-1)
    assert abs(m["train/discounted_return"][tr][-1]) <= 1.0
    assert all(np.isfinite(m[f"adam/{n}"][tr]).any() for n in ("conv1", "conv4", "dense", "policy", "value"))
    for group in ("loss/", "demo/loss_"):  # worker phase times and the critic's explained variance, both groups
        for phase in ("collect_s", "loss_s", "push_s"):
            assert (m[f"{group}{phase}"][tr] > 0).any(), group + phase
        ev = m[f"{group}explained_variance"][tr]
        assert np.isfinite(ev).any() and (ev[np.isfinite(ev)] <= 1.0).all()
    ck = load_checkpoint(run / "last.pt")
    final = load_checkpoint(run / "final.pt")
    assert ck["counters"]["frames"] == final["counters"]["frames"] == int(m["frames"][-1])
    steps = {float(s["step"]) for s in ck["optimizer"]["state"].values()}
    assert len(steps) == 1 and 0 < steps.pop() <= ck["counters"]["updates"]  # Hogwild may lose a few increments
    assert ck["config"]["k"] == 1 and ck["config"]["demo"]["rollouts"] == 4


@pytest.mark.slow
def test_run_evaluation_equals_pomrl_evaluate_on_the_run_dir(tiny_run):
    """eval.json (both modes) == python -m pomrl.evaluate agent=checkpoint ckpt=RUN_DIR with its own command;
    the train output ends with the sampled and then the greedy contract line; one eval row in metrics.csv."""
    run = tiny_run
    ev = json.loads((run / "eval.json").read_text())
    assert ev["final"] and ev["checkpoint"] == "final.pt" and ev["games"] == 8 and ev["seed"] == 0
    assert ev["frames"] == load_checkpoint(run / "final.pt")["counters"]["frames"]
    assert ev["opp"] == "static" and (ev["start_mode"], ev["tie_mode"]) == ("random_corners", "paper")
    assert len(ev["history"]) == 1 and ev["history"][0]["greedy"] == ev["greedy"]
    lines = (run / "stderr.txt").read_text().strip().splitlines()
    assert lines[-1] == last_line(ev["greedy"]) and lines[-2] == last_line(ev["sample"], "eval (sample)")
    m = read_metrics(run / "metrics.csv")
    assert m["eval/greedy_reward_mean"][-1] == pytest.approx(ev["greedy"]["mean_reward"], abs=1e-5)
    assert m["eval/sample_ci_hi"][-1] == pytest.approx(ev["sample"]["ci95"][1], abs=1e-5)
    assert np.isfinite(m["eval/greedy_win_rate"]).sum() == 1 and np.isnan(m["train/reward_mean"][-1])
    for mode in ("greedy", "sample"):
        cmd = shlex.split(ev[mode]["command"])
        assert cmd[:3] == ["python", "-m", "pomrl.evaluate"] and f"ckpt={run}" in cmd
        out = run.parent / f"evaluate_{mode}"
        p = subprocess.run(
            [sys.executable, *cmd[1:], f"hydra.run.dir={out}"], capture_output=True, text=True, timeout=300
        )
        assert p.returncode == 0, p.stderr
        rep = json.loads((out / "eval.json").read_text())["summary"]
        for k in ("W", "L", "T", "mean_reward", "ci95", "kills", "suicides", "mean_length", "by_seat"):
            assert rep[k] == ev[mode][k], (mode, k)
        assert p.stdout.strip().splitlines()[-1] == last_line(ev[mode])


@pytest.mark.slow
def test_ship_writes_a_small_model_and_its_card(tiny_run, tmp_path):
    from pomrl.checkpoint import load_policy
    from pomrl.ship import ship

    card = json.loads(ship(tiny_run, "pi_a3c_static", tmp_path / "models", log=lambda msg: None).read_text())
    pt = tmp_path / "models" / "pi_a3c_static.pt"
    assert pt.stat().st_size < (tiny_run / "final.pt").stat().st_size / 2  # no optimiser state
    assert card["eval"]["played_by"] == "the training run (eval.json)"
    ev = json.loads((tiny_run / "eval.json").read_text())
    assert card["eval"]["greedy"]["W"] == ev["greedy"]["W"] and card["frames"] == ev["frames"]
    assert f"ckpt={pt}" in card["eval"]["greedy"]["command"]
    assert card["train_command"].startswith("python -m pomrl.train ") and "total_frames=2000" in card["train_command"]
    assert card["metrics_last_row"]["frames"] <= card["frames"] and "train/reward_mean" in card["metrics_last_row"]
    assert card["config"]["k"] == 1 and card["algo"] == "pi_a3c" and card["opp"] == "static"
    policy = load_policy(pt)
    assert policy is not None
    with pytest.raises(ValueError, match="a shipped model"):
        load_checkpoint(pt)  # not resumable


@pytest.mark.slow
def test_resume_continues_from_the_checkpoint_and_refuses_a_changed_config(tiny_run):
    run = tiny_run
    rows = csv_rows(run / "metrics.csv")
    m = read_metrics(run / "metrics.csv")
    ck = load_checkpoint(run / "last.pt")
    frames1 = ck["counters"]["frames"]
    # resume: counters continue, the CSV is appended (one header), the model starts from the checkpoint
    p = train_cli([*TINY, "total_frames=4000", f"resume={run}"], run.parent, timeout=300)
    assert p.returncode == 0, p.stderr
    from pomrl.ship import resume_commands

    [resumed] = resume_commands(run)  # config.yaml keeps the first command; train.log records the continuation
    assert resumed.startswith("python -m pomrl.train ") and f"resume={run}" in resumed
    assert "total_frames=4000" in resumed
    rows2 = csv_rows(run / "metrics.csv")
    assert rows2[: len(rows)] == rows and sum(r == COLUMNS for r in rows2) == 1
    m2 = read_metrics(run / "metrics.csv")
    new = m2["frames"][len(rows) - 1 :]
    assert new[0] > frames1 and new[-1] >= 4000
    assert all(b >= a for a, b in zip(m2["frames"], m2["frames"][1:]))
    assert m2["wall_s"][len(rows) - 1] > m["wall_s"][-1]
    ck2 = load_checkpoint(run / "last.pt")
    assert ck2["counters"]["frames"] >= 4000 and ck2["counters"]["segment"] == 1
    assert ck2["counters"]["updates"] > ck["counters"]["updates"]
    assert any(not torch.equal(ck["model"][k], ck2["model"][k]) for k in ck["model"])
    ev = json.loads((run / "eval.json").read_text())  # the resumed run's evaluation joins the history
    assert len(ev["history"]) == 2 and ev["frames"] == ck2["counters"]["frames"] > ev["history"][0]["frames"]

    # a resume whose config differs is refused (one line, exit 2), nothing appended
    p = train_cli([*TINY, "total_frames=6000", "algo.lr=0.01", f"resume={run}"], run.parent)
    assert p.returncode == 2 and "config differs from the run's at algo.lr" in p.stderr
    assert csv_rows(run / "metrics.csv") == rows2

    # a bare resume (only resume=, budgets, reporting) goes on with the run's own config: TINY is not repeated
    p = train_cli(["total_frames=3000", f"resume={run}"], run.parent)
    assert p.returncode == 2 and "its budget is spent (4" in p.stderr and "raise total_frames=" in p.stderr
    assert csv_rows(run / "metrics.csv") == rows2
    p = train_cli(["total_frames=6000", f"resume={run}"], run.parent, timeout=300)
    assert p.returncode == 0, p.stderr
    assert load_checkpoint(run / "last.pt")["config"]["demo"]["rollouts"] == 4  # TINY's, not the default 75
    assert load_checkpoint(run / "last.pt")["counters"]["frames"] >= 6000
    assert resume_commands(run)[-1] == shlex.join(["python", "-m", "pomrl.train", "total_frames=6000", f"resume={run}"])

    # a metrics.csv with a column this version does not write stops the resume with one line, the file untouched
    text = (run / "metrics.csv").read_text().replace("frames,", "frames,gone/metric,", 1)
    (run / "metrics.csv").write_text(text)
    p = train_cli(["total_frames=8000", f"resume={run}"], run.parent)
    assert p.returncode == 2 and "its columns differ from this version's metrics" in p.stderr
    assert "Traceback" not in p.stderr and (run / "metrics.csv").read_text() == text
    assert resume_commands(run)[-1].endswith("total_frames=6000 resume=" + str(run))  # the failed one is not counted


def test_failing_worker_stops_the_run_with_its_traceback(tmp_path):
    from pomrl.a3c.runner import run_training

    cfg = compose_cfg(*TINY, "k=0", "total_frames=100000")
    t0 = time.monotonic()
    res = run_training(cfg, tmp_path, env_factory=failing_env_factory, stream=open(os.devnull, "w"))
    assert res.status == "failed"
    assert "boom: the env factory failed on purpose" in res.error
    assert "Traceback" in res.error and "failing_env_factory" in res.error
    assert time.monotonic() - t0 < 60
    assert (tmp_path / "last.pt").is_file() and not (tmp_path / "final.pt").exists()


def test_one_worker_with_the_torchrl_collector_runs_to_its_frame_budget(tmp_path):
    from pomrl.a3c.runner import run_training

    cfg = compose_cfg(*TINY, "workers=1", "k=0", "algo.collect=collector", "total_frames=400")
    res = run_training(cfg, tmp_path, stream=open(os.devnull, "w"))
    assert res.status == "finished", res.error
    assert res.frames >= 400 and res.updates == res.frames // 20
    m = read_metrics(tmp_path / "metrics.csv")
    assert m["train/frames"][-1] == res.frames and m["demo/frames"][-1] == 0
    assert np.nanmax(m["loss/collect_s"]) > 0 and np.nanmax(m["loss/loss_s"]) > 0 and np.nanmax(m["loss/push_s"]) > 0
    assert np.isfinite(m["loss/explained_variance"]).any() and np.isnan(m["demo/loss_collect_s"]).all()


@pytest.mark.slow
def test_sigint_stops_workers_and_writes_a_final_checkpoint(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "pomrl.train", *TINY, "total_frames=0", "time_limit_s=600", f"hydra.run.dir={run}"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            if (run / "metrics.csv").exists() and len(csv_rows(run / "metrics.csv")) >= 3:
                break
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted; checkpoint written" in err and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("eval: W/L/T = ")  # the interrupted run was evaluated
    assert json.loads((run / "eval.json").read_text())["final"]
    ck = load_checkpoint(run / "final.pt")
    assert ck["counters"]["frames"] > 0
    assert load_checkpoint(run / "last.pt")["counters"]["frames"] == ck["counters"]["frames"]


@pytest.mark.slow
def test_periodic_evaluations_keep_the_run_going_and_join_the_history(tmp_path):
    from pomrl.a3c.runner import run_training

    cfg = compose_cfg(*TINY, "workers=1", "k=0", "total_frames=0", "time_limit_s=40", "eval_every_s=3", "eval_games=2")
    res = run_training(cfg, tmp_path, stream=open(os.devnull, "w"))
    assert res.status == "finished", res.error
    ev = json.loads((tmp_path / "eval.json").read_text())
    hist = ev["history"]
    assert len(hist) >= 2 and ev["final"] and hist[-1]["frames"] == ev["frames"] == res.frames
    assert not any(h["final"] or h["greedy"]["command"] for h in hist[:-1])  # periodic: weights not kept
    assert all(a["frames"] <= b["frames"] for a, b in zip(hist, hist[1:])) and hist[0]["frames"] < res.frames
    m = read_metrics(tmp_path / "metrics.csv")
    rows = np.isfinite(m["eval/greedy_reward_mean"])
    assert rows.sum() == len(hist) and training_rows(m)[~rows].all()
    assert m["frames"][rows].tolist() == [h["frames"] for h in hist]
    assert res.eval_lines[-1].startswith("eval: W/L/T = ") and res.evaluation["frames"] == res.frames


def test_eval_select_keeps_the_best_validation_weights_and_tests_them_on_unseen_boards(tmp_path):
    """``eval_select=greedy``: the periodic evaluations (and one of the final weights) play the validation seed;
    ``best.pt`` holds the first of the best-scoring ones, its test evaluation plays ``eval_seed``'s boards and
    is what those weights score there; ``pomrl.ship --checkpoint best.pt`` ships them with that evaluation."""
    from pomrl.a3c.runner import run_evaluation, run_training
    from pomrl.ship import ship

    cfg = compose_cfg(
        *TINY, "workers=1", "k=0", "total_frames=0", "time_limit_s=15", "eval_every_s=2", "eval_games=3",
        "eval_select=greedy", "eval_select_seed=7", "eval_seed=3",
    )  # fmt: skip
    res = run_training(cfg, tmp_path, stream=open(os.devnull, "w"))
    assert res.status == "finished", res.error
    ev = json.loads((tmp_path / "eval.json").read_text())
    select = [h for h in ev["history"] if h["split"] == "select"]
    tests = [h for h in ev["history"] if h["split"] == "test"]
    assert len(select) >= 2 and all(h["seed"] == 7 and not h["final"] for h in select)
    assert len(tests) == 1 and tests[0]["final"] and tests[0]["seed"] == 3 and ev["final"] and ev["seed"] == 3
    assert select[-1]["frames"] == tests[0]["frames"] == res.frames  # the final weights were a candidate too
    scores = [h["greedy"]["mean_reward"] for h in select]
    chosen = select[scores.index(max(scores))]  # the first of the best
    best = ev["best"]
    assert best["frames"] == chosen["frames"] and best["select"] == {
        "mode": "greedy", "seed": 7, "games": 3, "mean_reward": max(scores)
    }  # fmt: skip
    ck = load_checkpoint(tmp_path / "best.pt", kinds=("model",))
    assert ck["counters"]["frames"] == best["frames"]
    test = best["test"]
    assert test["seed"] == 3 and test["split"] == "test" and test["checkpoint"] == "best.pt" and not test["final"]
    assert f"ckpt={tmp_path / 'best.pt'} " in test["greedy"]["command"]
    again = run_evaluation(cfg, ck["model"], lambda: False, None)  # best.pt's weights on the test boards
    for mode in ("greedy", "sample"):
        assert {k: again[mode][k] for k in ("W", "L", "T")} == {k: test[mode][k] for k in ("W", "L", "T")}
    assert res.eval_lines[0].startswith("eval best.pt (greedy, frame ") and res.eval_lines[-1].startswith("eval: ")
    card_path = ship(tmp_path, "chosen", tmp_path / "models", log=lambda _: None, checkpoint="best.pt")
    card = json.loads(card_path.read_text())
    assert card["source"]["checkpoint"] == "best.pt" and card["frames"] == best["frames"]
    assert card["eval"]["played_by"] == "the training run (eval.json)"
    assert card["eval"]["greedy"]["W"] == test["greedy"]["W"]
    assert card["ship_command"].endswith("chosen --checkpoint best.pt")


def test_a_resumed_run_continues_the_choice_only_when_its_score_compares(tmp_path):
    from pomrl.a3c.runner import _read_eval_json, _saved_best

    def _read_eval_best(run_dir, cfg):
        return _saved_best(_read_eval_json(run_dir / "eval.json"), run_dir, cfg)

    cfg = {"eval_select": "greedy", "eval_select_seed": 1, "eval_games": 200}
    best = {"frames": 10, "select": {"mode": "greedy", "seed": 1, "games": 200, "mean_reward": 0.5}, "test": {}}
    (tmp_path / "eval.json").write_text(json.dumps({"history": [], "best": best}))
    assert _read_eval_best(tmp_path, cfg) is None  # no best.pt: nothing to continue
    (tmp_path / "best.pt").write_bytes(b"")
    assert _read_eval_best(tmp_path, cfg) == {k: v for k, v in best.items() if k != "test"}
    for change in ({"eval_select": "sample"}, {"eval_select_seed": 2}, {"eval_games": 100}):
        assert _read_eval_best(tmp_path, {**cfg, **change}) is None  # another score: the choice starts again
    (tmp_path / "eval.json").write_text("{not json")
    assert _read_eval_best(tmp_path, cfg) is None
