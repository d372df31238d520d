"""Every public reference transition must be reproduced exactly (docs/reference/traces.md comparison rules)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from pomrl.sim.conformance import read_episodes, replay_episode

DATA = Path(__file__).resolve().parents[1] / "data"

TRACE_FILES = sorted(p for p in DATA.glob("*.jsonl.gz") if "decisions" not in p.name)


def test_trace_files_are_bundled():
    names = {p.name for p in TRACE_FILES}
    assert {"scenarios.jsonl.gz", "fuzz_random_states.jsonl.gz", "stress_biased_random.jsonl.gz"} <= names
    assert len(TRACE_FILES) == 9


@pytest.mark.parametrize("path", TRACE_FILES, ids=lambda p: p.name)
def test_every_transition_matches(path):
    ok = total = 0
    bad = []
    for ep in read_episodes(str(path)):
        m, n, first = replay_episode(ep)
        ok += m
        total += n
        if first:
            bad.append((ep.get("scenario", ep.get("seed", ep.get("fuzz_id"))), first))
    assert total > 0
    assert ok == total, bad[:5]


def test_cli_contract(tmp_path):
    files = [str(DATA / "scenarios.jsonl.gz"), str(DATA / "static_vs_static.jsonl.gz")]
    out = subprocess.run([sys.executable, "-m", "pomrl.sim.conformance", *files], capture_output=True, text=True)
    lines = out.stdout.strip().splitlines()
    assert out.returncode == 0, out.stdout + out.stderr
    assert len(lines) == 3
    assert lines[-1] == "conformance: 1719/1719 transitions match"


def test_cli_fails_on_a_corrupted_trace(tmp_path):
    import gzip
    import json

    with gzip.open(DATA / "scenarios.jsonl.gz", "rt") as f:
        ep = json.loads(f.readline())
    ep["steps"][-1]["s"]["agents"][0]["ammo"] += 1  # the recorded last outcome no longer follows from the rules
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps(ep) + "\n")
    out = subprocess.run([sys.executable, "-m", "pomrl.sim.conformance", str(bad)], capture_output=True, text=True)
    n = len(ep["steps"])
    assert out.returncode == 1
    assert out.stdout.strip().splitlines()[-1] == f"conformance: {n - 1}/{n} transitions match"
