"""pomrl.report: one Markdown row per run (frames, columns at minute marks, evaluation), and a mean +- sd row."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from pomrl.report import main, report_rows

COLUMNS = [
    "frames",
    "wall_s",
    "train/frames",
    "demo/frames",
    "train/reward_mean",
    "train/suicide_rate",
    "train/episode_len",
    "train/bomb_rate",
    "eval/sample_reward_mean",
]


def write_run(d, rewards, demo_frames=0, evaluation=None):
    """A run logging every 30 s: reward ``rewards[i]`` at row ``i``, then an eval row (training columns empty)."""
    d.mkdir(parents=True)
    with open(d / "metrics.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for i, r in enumerate(rewards):
            w.writerow([i * 1000, i * 30.0, i * 800, i * demo_frames, r, 1.0 - i / 10, 30 + 10 * i, 0.005, ""])
        w.writerow([len(rewards) * 1000, len(rewards) * 30.0, "", "", "", "", "", "", 0.5])
    if evaluation is not None:
        (d / "eval.json").write_text(json.dumps(evaluation))


def ev(reward, w, l, t):
    return {"mean_reward": reward, "W": w, "L": l, "T": t}


def test_rows_per_seed_and_mean(tmp_path, capsys):
    write_run(
        tmp_path / "cell=variant=a" / "seed=0",
        [-1.0, -0.8, -0.6, -0.4, -0.2],
        demo_frames=200,
        evaluation={"sample": ev(-0.5, 40, 140, 20), "greedy": ev(-0.7, 20, 160, 20)},
    )
    write_run(
        tmp_path / "cell=variant=a" / "seed=1",
        [-1.0, -1.0, -0.9, -0.8, -0.6],
        demo_frames=200,
        evaluation={"sample": ev(-0.3, 50, 110, 40), "greedy": ev(-0.9, 10, 180, 10)},
    )
    write_run(tmp_path / "cell=variant=b" / "seed=0", [-1.0, -1.0, -1.0, -1.0, -1.0])  # no eval.json
    rows = report_rows(tmp_path, [0.5, 2.0])
    assert [(r["variant"], r["seed"]) for r in rows] == [
        ("variant=a", "0"),
        ("variant=a", "1"),
        ("variant=a", "mean +- sd"),
        ("variant=b", "0"),
    ]
    a0 = rows[0]
    # minute 0.5 = 30 s = row 1; minute 2 = 120 s = row 4 (the last training row; the eval row has no reward)
    assert a0["train/reward_mean@0.5"] == -0.8 and a0["train/reward_mean@2"] == -0.2
    assert a0["frames_train"] == 3200 and a0["frames_demo"] == 800
    mean, sd = rows[2]["sample_reward"]
    assert mean == pytest.approx(-0.4) and sd == pytest.approx(0.1414, abs=1e-4)
    main([f"run={tmp_path}", "at=0.5,2"])
    out = capsys.readouterr().out
    a0_row = "| 0.00 + 0.00 M | -0.80 -0.20 | 0.90 0.60 | 40 70 | 0.005 | -0.50 (40/140/20) | -0.70 (20/160/20) |"
    assert "| `a` | 0 " + a0_row in out
    assert "| `a` | mean +- sd |  | -0.90 +- 0.14 -0.40 +- 0.28 |" in out
    assert "| `b` | 0 | 0.00 + 0.00 M | -1.00 -1.00 | 0.90 0.60 | 40 70 | 0.005 | - | - |" in out
    table = [line for line in out.splitlines() if line.startswith("|")]
    assert len(table) == 6 and len({line.count("|") for line in table}) == 1  # header, rule, 4 rows: same columns
    saved = list(csv.DictReader(open(tmp_path / "plots" / "report.csv")))
    assert len(saved) == 4 and saved[0]["sample_wlt"] == "40/140/20"
    # at equal frames: 1000 frames per row, so 0.002 M frames = row 2 and 0.0035 M = row 3 (the first on a tie)
    by_frames = report_rows(tmp_path, [0.002, 0.0035], by="frames")
    assert by_frames[0]["train/reward_mean@0.002"] == -0.6 and by_frames[0]["train/reward_mean@0.0035"] == -0.4
    # past the run's last row (4000 frames) by more than one logging gap: not reached, so no value
    beyond = report_rows(tmp_path, [0.0045, 0.006], by="frames")[0]
    assert beyond["train/reward_mean@0.0045"] == -0.2 and np.isnan(beyond["train/reward_mean@0.006"])
    main([f"run={tmp_path}", "at=0.002", "by=frames"])
    assert "train/reward_mean at 0.002 M frames" in capsys.readouterr().out


def test_bad_arguments_give_one_line_errors(tmp_path):
    with pytest.raises(SystemExit, match="required"):
        main([f"run={tmp_path}"])
    with pytest.raises(SystemExit, match="at must be minutes"):
        main([f"run={tmp_path}", "at=one"])
    with pytest.raises(SystemExit, match="no metrics.csv"):
        main([f"run={tmp_path}", "at=1"])
    with pytest.raises(SystemExit, match=r"by must be minutes \| frames, got .hours."):
        main([f"run={tmp_path}", "at=1", "by=hours"])
    with pytest.raises(SystemExit, match="at must be millions of frames"):
        main([f"run={tmp_path}", "at=x", "by=frames"])
    with pytest.raises(SystemExit, match="unknown argument"):
        main([f"run={tmp_path}", "at=1", "colour=red"])
    write_run(tmp_path / "run", [-1.0, -1.0])
    (tmp_path / "run" / "eval.json").write_text("{not json")
    with pytest.raises(SystemExit, match="eval.json: not valid JSON"):
        main([f"run={tmp_path}", "at=1"])
