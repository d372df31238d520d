"""pomrl.plot: seeds of a variant are aggregated into mean and std on a common grid."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from pomrl.plot import find_runs, main, plot


def write_run(d, rewards, wall_step=2.0):
    d.mkdir(parents=True)
    with open(d / "metrics.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frames", "episodes", "wall_s", "train/reward_mean"])
        for i, r in enumerate(rewards):
            w.writerow([i * 100, i, i * wall_step, r])


def test_seeds_are_grouped_and_averaged(tmp_path):
    write_run(tmp_path / "cell=a" / "seed=0", [0.0, 0.2, 0.4, 0.6])
    write_run(tmp_path / "cell=a" / "seed=1", [0.0, 0.4, 0.8, 1.0])
    write_run(tmp_path / "cell=b" / "seed=0", [-1.0, -1.0, -1.0, -1.0])
    runs = find_runs(tmp_path)
    assert sorted(runs) == ["a", "b"] and len(runs["a"]) == 2
    png, data = plot(tmp_path, tmp_path / "plots", points=4)
    assert png.stat().st_size > 10_000
    rows = list(csv.DictReader(open(data)))
    a = [r for r in rows if r["variant"] == "a" and r["x"] == "frames"]
    assert [float(r["value"]) for r in a] == [0, 100, 200, 300]
    assert np.allclose([float(r["mean"]) for r in a], [0.0, 0.3, 0.6, 0.8])
    sd_n_minus_1 = np.array([0.0, 0.1, 0.2, 0.2]) * np.sqrt(2)  # the spread of the 2 seeds, with n - 1
    assert np.allclose([float(r["std"]) for r in a], sd_n_minus_1)
    b = [r for r in rows if r["variant"] == "b" and r["x"] == "wall_s"]
    assert all(float(r["mean"]) == -1.0 and r["seeds"] == "1" for r in b)


def test_final_table(tmp_path, capsys):
    write_run(tmp_path / "cell=a" / "seed=0", [0.0, 0.2, 0.4, 0.6])
    write_run(tmp_path / "cell=a" / "seed=1", [0.0, 0.4, 0.8, 1.0])
    main([f"run={tmp_path}"])
    out = capsys.readouterr().out
    assert "| a | 2 | +0.800 +- 0.283 | +0.60 +1.00 | 300 | 6 |" in out
    assert (tmp_path / "plots" / "final.csv").exists()


def test_bad_arguments_give_one_line_errors(tmp_path, capsys):
    with pytest.raises(SystemExit, match="is not a directory"):
        main([f"run={tmp_path / 'missing'}"])
    with pytest.raises(SystemExit, match="no metrics.csv"):
        main([f"run={tmp_path}"])
    with pytest.raises(SystemExit, match="unknown argument"):
        main([f"run={tmp_path}", "colour=red"])


def test_any_column_with_empty_cells_is_plotted(tmp_path, capsys):
    """An eval column is empty on training rows (and the training columns on eval rows): those rows are skipped."""
    d = tmp_path / "run"
    d.mkdir()
    with open(d / "metrics.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frames", "wall_s", "train/reward_mean", "eval/greedy_reward_mean"])
        w.writerows([[0, 0, -1.0, ""], [100, 1, -0.8, ""], [100, 2, "", -0.5], [200, 3, -0.6, ""], [200, 4, "", 0.5]])
    png, data = plot(tmp_path, tmp_path / "plots", metric="eval/greedy_reward_mean", points=3)
    rows = [r for r in csv.DictReader(open(data)) if r["x"] == "frames"]
    assert [float(r["value"]) for r in rows] == [100, 150, 200]
    assert np.allclose([float(r["mean"]) for r in rows], [-0.5, 0.0, 0.5])
    main([f"run={tmp_path}", "metric=train/reward_mean", f"out={tmp_path / 'p2'}"])
    assert "| run | 1 | -0.600 +- 0.000 |" in capsys.readouterr().out  # the last logged training value
    with pytest.raises(SystemExit, match="2 or more logged values of 'eval/sample_reward_mean'"):
        main([f"run={tmp_path}", "metric=eval/sample_reward_mean"])


def test_one_eval_row_per_run_still_gives_the_table_over_seeds(tmp_path, capsys):
    """The end-of-run evaluation is one row per run: no curve, but its mean +- sd over seeds (n - 1) is printed."""
    for seed, reward in ((0, 0.5), (1, 0.7), (2, 0.9)):
        d = tmp_path / "cell=a" / f"seed={seed}"
        d.mkdir(parents=True)
        with open(d / "metrics.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["frames", "wall_s", "train/reward_mean", "eval/sample_reward_mean"])
            w.writerows([[100, 1, 0.1, ""], [200, 2, 0.2, ""], [200, 3, "", reward]])
    main([f"run={tmp_path}", "metric=eval/sample_reward_mean"])
    captured = capsys.readouterr()
    assert "| a | 3 | +0.700 +- 0.200 | +0.50 +0.70 +0.90 | 200 | 3 |" in captured.out
    assert "no curve drawn" in captured.err
    assert (tmp_path / "plots" / "final.csv").exists() and not (tmp_path / "plots" / "curves.png").exists()


def test_values_at_minute_marks_are_the_nearest_logged_rows(tmp_path, capsys):
    """``at=``: each seed's value on the row (with the metric logged) nearest each minute, then mean +- sd (n - 1)."""
    write_run(tmp_path / "cell=a" / "seed=0", [0.0, 0.1, 0.2, 0.3, 0.4], wall_step=60.0)  # rows at 0, 1, 2, 3, 4 min
    write_run(tmp_path / "cell=a" / "seed=1", [0.0, 0.3, 0.4, 0.5, 0.6], wall_step=60.0)
    d = tmp_path / "cell=b" / "seed=0"
    d.mkdir(parents=True)
    with open(d / "metrics.csv", "w", newline="") as f:  # an empty cell at 2 min: the row at 2.5 min is nearest
        w = csv.writer(f)
        w.writerow(["frames", "episodes", "wall_s", "train/reward_mean"])
        w.writerows([[0, 0, 0, -1.0], [100, 1, 120, ""], [200, 2, 150, -0.5], [300, 3, 240, 0.5]])
    main([f"run={tmp_path}", "at=0,1.9,4"])
    out = capsys.readouterr().out
    assert "| a | seed=0 | +0.00 +0.20 +0.40 |" in out
    assert "| a | seed=1 | +0.00 +0.40 +0.60 |" in out
    assert "| a | mean +- sd | +0.00 +- 0.00 +0.30 +- 0.14 +0.50 +- 0.14 |" in out
    assert "| b | seed=0 | -1.00 -0.50 +0.50 |" in out
    rows = list(csv.DictReader(open(tmp_path / "plots" / "at.csv")))
    assert [r["seed"] for r in rows] == ["seed=0", "seed=1", "mean", "sd", "seed=0"]
    assert np.isclose(float(rows[3]["1.9"]), 0.2 / np.sqrt(2))


def test_bad_minute_marks_give_a_one_line_error(tmp_path):
    write_run(tmp_path / "cell=a" / "seed=0", [0.0, 0.1])
    for bad in ("at=", "at=1,x", "at=-1", "at=nan"):
        with pytest.raises(SystemExit, match="at must be minutes >= 0, comma-separated"):
            main([f"run={tmp_path}", bad])
