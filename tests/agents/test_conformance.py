"""SimpleAgent against the recorded reference decisions (tests/data/simple_agent_decisions.jsonl.gz)."""

from __future__ import annotations

import copy
import gzip
import json

import numpy as np
import pytest

from pomrl.agents import MEMORY_SIZE
from pomrl.agents.conformance import main, memory_from_json, memory_to_json, replay_episode
from pomrl.agents.draws import draw, make_tape, tape_problems
from pomrl.sim.conformance import read_episodes
from pomrl.sim.rng import make_rng, uniform


@pytest.fixture(scope="module")
def episodes(data_dir):
    return list(read_episodes(str(data_dir / "simple_agent_decisions.jsonl.gz")))


def test_exact_replay_matches_every_decision(episodes):
    ok = total = 0
    for ep in episodes:
        m, n, first = replay_episode(ep)
        assert first is None, first
        ok += m
        total += n
    assert total == sum(len(ep["decisions"]) for ep in episodes) == 4914
    assert ok == total


def test_own_rng_agreement_band(episodes):
    """Own stream, own memory: measured 67.8-69.6% over seeds 0-4 (docs/reference/traces.md's 69.6-70.6% is measured
    from the recorded memory, next test). The band 65-73% is +-4 points around that: wide enough for the seed
    spread (~1 point), narrow enough that a wrong tie-break, scan order or branch (which lose many points) fails.
    """
    for seed in (0, 1):
        rng = make_rng(seed)
        ok = total = 0
        for ep in episodes:
            m, n, _ = replay_episode(ep, rng)
            ok += m
            total += n
        assert 0.65 <= ok / total <= 0.73, (seed, ok / total)


def test_own_rng_with_recorded_memory_matches_readme_band(episodes):
    """docs/reference/traces.md: 69.6-70.6% (median ~70%) for a correct agent; we allow 68-72.5%."""
    rng = make_rng(3)
    ok = total = 0
    for ep in episodes:
        m, n, _ = replay_episode(ep, rng, recorded_memory=True)
        ok += m
        total += n
    assert 0.68 <= ok / total <= 0.725, ok / total


def test_replay_detects_wrong_records(episodes):
    ep = copy.deepcopy(episodes[0])
    i = next(i for i, d in enumerate(ep["decisions"]) if d["rng"] and d["rng"][-1][0] == "choice")
    dec = ep["decisions"][i]
    dec["action"] = (dec["action"] + 1) % 6
    m, n, first = replay_episode(ep)
    assert m == n - 1 and "action" in first
    ep = copy.deepcopy(episodes[0])
    ep["decisions"][i]["rng"].append(["random", 0.25, "extra"])
    m, n, first = replay_episode(ep)
    assert m == n - 1 and "draws" in first
    ep = copy.deepcopy(episodes[0])
    last = ep["decisions"][i]["rng"][-1]
    last[1] += 1  # a choice among one more option than the agent has
    last[2] = min(last[2], last[1] - 1)
    m, n, first = replay_episode(ep)
    assert m <= n - 1 and first is not None


def test_memory_json_round_trip():
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    d = {"recently_visited_positions": [[1, 1], [1, 2], [7, 0]], "prev_direction": 3}
    memory_from_json(d, mem)
    assert memory_to_json(mem) == d
    with pytest.raises(ValueError, match="prev_direction"):
        memory_from_json({"recently_visited_positions": [], "prev_direction": 7}, mem)
    with pytest.raises(ValueError, match="off the board"):
        memory_from_json({"recently_visited_positions": [[8, 0]], "prev_direction": None}, mem)


def test_tape_replays_and_checks_kinds():
    tape = make_tape([["random", 0.75, "x"], ["choice", 3, 2, "y"]])
    assert draw(tape, 0) == 0.75
    assert int(draw(tape, 3) * 3) == 2
    assert tape_problems(tape, [["random", 0.75], ["choice", 3, 2]]) == []
    tape = make_tape([["choice", 3, 2]])
    draw(tape, 4)
    draw(tape, 0)
    probs = tape_problems(tape, [["choice", 3, 2]])
    assert any("used 2 draws" in p for p in probs) and any("choice(4)" in p for p in probs)
    for bad in (["random", 1.5], ["choice", 2, 2], ["coin", 1], "x"):
        with pytest.raises(ValueError, match="rng draw 0"):
            make_tape([bad])
    # a live stream is uniform() of pomrl.sim.rng
    r1, r2 = make_rng(9), make_rng(9)
    assert [draw(r1, 0) for _ in range(5)] == [uniform(r2) for _ in range(5)]


def test_cli_last_lines_and_exit_status(episodes, tmp_path, capsys):
    good = tmp_path / "two.jsonl.gz"
    with gzip.open(good, "wt") as f:
        for ep in episodes[:2]:
            f.write(json.dumps(ep) + "\n")
    n = sum(len(ep["decisions"]) for ep in episodes[:2])
    assert main([str(good)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == f"simple-agent replay: {n}/{n} decisions match"
    bad_ep = copy.deepcopy(episodes[0])
    bad_ep["decisions"][0]["action"] = (bad_ep["decisions"][0]["action"] + 1) % 6
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps(bad_ep) + "\n")
    assert main([str(bad)]) == 1
    m = len(bad_ep["decisions"])
    assert capsys.readouterr().out.splitlines()[-1] == f"simple-agent replay: {m - 1}/{m} decisions match"
    assert main([str(good), "--own-rng", "1"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert last.startswith("simple-agent agreement: ") and last.endswith("%")
    broken = tmp_path / "broken.jsonl"
    broken.write_text("{not json\n")
    assert main([str(broken)]) == 1
    assert "error" in capsys.readouterr().out
