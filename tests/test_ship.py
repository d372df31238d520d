"""python -m pomrl.ship: a small model file (kind "model", no optimiser state) and its card; the card's numbers
are those of pomrl.evaluate on the shipped file; one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from pomrl import evaluate as ev
from pomrl.a3c.metrics import CSVWriter
from pomrl.a3c.shared import SharedAdam
from pomrl.checkpoint import FINAL, load_checkpoint, load_policy, save_checkpoint
from pomrl.config import CONF_DIR
from pomrl.models import make_actor_critic
from pomrl.ship import HEADERS, main, ship

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def run_dir(tmp_path):
    """A run directory as a training leaves it, minus eval.json (so ship plays the evaluation itself)."""
    run = tmp_path / "run"
    run.mkdir()
    torch.manual_seed(1)
    model = make_actor_critic({"compute_dtype": "float32"})
    cfg = {
        "model": {"name": "paper", "compute_dtype": "float32"},
        "opp": {"name": "simple"},
        "env": {"start_mode": "random_corners", "tie_mode": "paper"},
        "algo": {"name": "a3c"},
        "demo": {"rollouts": 75},
        "k": 0,
        "seed": 3,
        "eval_games": 4,
        "eval_seed": 0,
        "eval_modes": ["greedy", "sample"],
    }
    counters = {"frames": 1234, "episodes": 56, "updates": 7, "wall_s": 8.5, "segment": 0, "metrics": {}}
    opt = SharedAdam(model.share_memory().parameters())
    save_checkpoint(run / FINAL, {"model": model.state_dict(), "optimizer": opt.state_dict(), "counters": counters,
                                  "config": cfg})  # fmt: skip
    (run / "config.yaml").write_text(HEADERS[0] + "pomrl/train.py k=0 opp=simple\nk: 0\n")
    out = CSVWriter(run / "metrics.csv")
    out.write({"frames": 1000, "fps": 50.0, "train/reward_mean": -0.5})
    out.write({"frames": 1234, "eval/greedy_reward_mean": -1.0})  # an evaluation row: not the last training row
    out.close()
    return run


def _compose(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="evaluate", overrides=list(overrides))


def test_ship_writes_model_and_card_that_pomrl_evaluate_reproduces(run_dir, tmp_path):
    models = tmp_path / "models"
    card_path = ship(run_dir, "a3c_simple", models, log=lambda msg: None)
    card = json.loads(card_path.read_text())
    pt = models / "a3c_simple.pt"
    data = torch.load(pt, weights_only=True)
    assert data["kind"] == "model" and "optimizer" not in data and "rng" not in data
    assert pt.stat().st_size < (run_dir / FINAL).stat().st_size / 2
    assert card["frames"] == 1234 and card["wall_s"] == 8.5 and card["algo"] == "a3c" and card["opp"] == "simple"
    assert card["train_command"] == "pomrl/train.py k=0 opp=simple"
    assert card["metrics_last_row"] == {"frames": 1000.0, "fps": 50.0, "train/reward_mean": -0.5}
    assert card["eval"]["played_by"] == "pomrl.ship" and card["eval"]["games"] == 4
    assert len(card["sha256"]) == 64 and card["bytes"] == pt.stat().st_size
    for mode in ("greedy", "sample"):
        cmd = card["eval"][mode]["command"].split()
        assert f"ckpt={pt}" in cmd and "opp=simple" in cmd and "games=4" in cmd
        rep = ev.evaluate(_compose(*cmd[3:]), tmp_path / mode)
        for k in ("W", "L", "T", "mean_reward", "ci95", "kills", "suicides"):
            assert rep["summary"][k] == card["eval"][mode][k], (mode, k)
    assert load_policy(pt) is not None
    with pytest.raises(ValueError, match="a shipped model .* not a train checkpoint") as e:
        load_checkpoint(pt)
    assert "\n" not in str(e.value)


def test_ship_errors_are_one_line(run_dir, tmp_path, capsys):
    models = tmp_path / "models"
    for args, needle in (
        ([str(tmp_path / "nope"), "x"], "no such run directory"),
        ([str(run_dir), "bad/name"], "name 'bad/name'"),
        ([str(tmp_path), "x"], "neither final.pt nor last.pt"),
    ):
        with pytest.raises(SystemExit) as e:
            main([*args, "--out", str(models)])
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0] and err[0].startswith("pomrl.ship: error: ")
    (models).mkdir()
    (models / "x.pt").write_bytes(b"")
    with pytest.raises(ValueError, match="exists already"):
        ship(run_dir, "x", models)


@pytest.mark.slow
def test_cli_prints_the_contract_lines(run_dir, tmp_path):
    models = tmp_path / "m"
    p = subprocess.run(
        [sys.executable, "-m", "pomrl.ship", str(run_dir), "pi_a3c_simple", "--out", str(models)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    card = json.loads((models / "pi_a3c_simple.json").read_text())
    assert lines[-1] == ev.last_line(card["eval"]["greedy"])
    assert lines[-2] == ev.last_line(card["eval"]["sample"], "eval (sample)")


def test_a_distilled_students_card_names_its_teacher_and_how_it_was_trained(tmp_path):
    from pomrl.ship import teacher_record

    assert teacher_record(None) is None
    run = tmp_path / "teacher"
    run.mkdir()
    (run / "config.yaml").write_text("# pomrl.train config (resolved); command: python -m pomrl.train seed=1\nk: 0\n")
    sample = {"W": 191, "L": 0, "T": 9, "mean_reward": 0.91, "suicides": 0}
    (run / "eval.json").write_text(json.dumps({"modes": ["sample"], "sample": sample, "action_filter": "safe"}))
    for teacher in (run, run / "final.pt"):  # a run directory, or a checkpoint inside it
        record = teacher_record(str(teacher))
        assert record["path"] == str(teacher) and record["train_command"] == "python -m pomrl.train seed=1"
        assert record["eval"] == {"sample": {"W": 191, "L": 0, "T": 9, "mean_reward": 0.91}, "action_filter": "safe"}
    gone = teacher_record(str(tmp_path / "nowhere" / "final.pt"))
    assert gone == {"path": str(tmp_path / "nowhere" / "final.pt"), "train_command": None}


def test_a_search_teachers_card_records_the_search_not_a_path(tmp_path, monkeypatch):
    from pomrl.ship import teacher_record

    monkeypatch.chdir(tmp_path)  # a config.yaml in the working directory must not be read as the teacher's run
    (tmp_path / "config.yaml").write_text("# pomrl.train config (resolved); command: python -m pomrl.train\n")
    demo = {"rollouts": 75, "opponent_model": "simple", "action_filter": "safe"}
    assert teacher_record("mcts", demo) == {"path": None, "search": demo}


def test_a_resumed_runs_continuations_are_read_from_its_train_log(tmp_path):
    from pomrl.cli import RESUMED
    from pomrl.ship import resume_commands

    assert resume_commands(tmp_path) == []  # no train.log
    log = ["[10s] frames 100", f"{RESUMED}python -m pomrl.train resume=r time_limit_s=20", "[20s] frames 200"]
    (tmp_path / "train.log").write_text("\n".join([*log, f"{RESUMED}python -m pomrl.train resume=r time_limit_s=30"]))
    assert resume_commands(tmp_path) == [
        "python -m pomrl.train resume=r time_limit_s=20",
        "python -m pomrl.train resume=r time_limit_s=30",
    ]
    # continuations that stopped before training (an error line, or straight to the next one) are not counted
    log += [f"{RESUMED}python -m pomrl.train resume=r time_limit_s=25", "pomrl.train: error: metrics.csv: ..."]
    log += [f"{RESUMED}python -m pomrl.train resume=r time_limit_s=30", f"{RESUMED}python -m pomrl.train resume=r x=1"]
    (tmp_path / "train.log").write_text("\n".join([*log, "[30s] frames 300"]))
    assert resume_commands(tmp_path) == [
        "python -m pomrl.train resume=r time_limit_s=20",
        "python -m pomrl.train resume=r x=1",
    ]
