"""python -m pomrl.evaluate: the Hydra entry (subprocess), the game loop (compose API), errors."""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from pomrl import evaluate as ev
from pomrl.agents.match import play_games
from pomrl.agents.match import summarize as match_summary
from pomrl.config import CONF_DIR

LAST = re.compile(
    r"^eval: W/L/T = (\d+)/(\d+)/(\d+), mean reward (-?\d+\.\d{3}) \(95% CI (-?\d+\.\d{3})\.\.(-?\d+\.\d{3})\)$"
)
ROOT = Path(__file__).resolve().parents[1]


def _compose(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="evaluate", overrides=list(overrides))


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pomrl.evaluate", *args], capture_output=True, text=True, cwd=ROOT, timeout=300
    )


def test_entry_point_prints_the_last_line_and_writes_eval_json(tmp_path):
    p = _run("agent=mcts", "opp=static", "games=2", "rollouts=10", "seed=3", f"hydra.run.dir={tmp_path}")
    assert p.returncode == 0, p.stderr
    last = p.stdout.strip().splitlines()[-1]
    m = LAST.match(last)
    assert m, last
    w, l, t = map(int, m.groups()[:3])
    rep = json.loads((tmp_path / "eval.json").read_text())
    s = rep["summary"]
    assert (w, l, t) == (s["W"], s["L"], s["T"]) and w + l + t == 2
    assert rep["rollouts"] == 10 and rep["config"]["demo"]["rollouts"] == 10
    assert rep["start_mode"] == "random_corners" and rep["tie_mode"] == "paper"  # paper mode by default
    assert rep["per_game"]["seat"] == [0, 1]
    assert float(m.group(4)) == pytest.approx(np.mean(rep["per_game"]["reward"]), abs=5e-4)


@pytest.mark.parametrize(
    ("args", "needle"), [(("agent=nobody",), "unknown agent 'nobody'"), (("opp=nobody",), "unknown opponent 'nobody'")]
)
def test_unknown_agent_or_opponent_is_a_one_line_error(tmp_path, args, needle):
    p = _run(*args, "games=1", f"hydra.run.dir={tmp_path}")
    assert p.returncode != 0
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], p.stderr
    assert not (tmp_path / "eval.json").exists()


def test_builtin_pairing_matches_play_games(tmp_path):
    """The Python loop uses play_games' seeding convention: the same games, the same counts."""
    cfg = _compose("agent=simple", "opp=static", "games=12", "seed=5")
    rep = ev.evaluate(cfg, tmp_path)
    ref = match_summary(play_games("simple", "static", 12, 5, "random_corners", "paper"))
    s = rep["summary"]
    assert (s["W"], s["L"], s["tie_double_death"], s["tie_timeout"]) == (
        ref["win"],
        ref["loss"],
        ref["tie_double_death"],
        ref["tie_timeout"],
    )
    assert s["mean_reward"] == pytest.approx(ref["mean_reward"])
    assert json.loads((tmp_path / "eval.json").read_text())["summary"] == s


def test_reproducible_and_reference_mode(tmp_path):
    a = ev.evaluate(_compose("agent=mcts", "opp=random", "games=4", "rollouts=8", "seed=1"), tmp_path / "a")
    b = ev.evaluate(_compose("agent=mcts", "opp=random", "games=4", "rollouts=8", "seed=1"), tmp_path / "b")
    assert a["per_game"] == b["per_game"]
    r = ev.evaluate(
        _compose("agent=random", "opp=random", "games=20", "seed=2", "env.tie_mode=reference"), tmp_path / "c"
    )
    pg = r["per_game"]
    for o, to, rew in zip(pg["outcome"], pg["timeout"], pg["reward"]):
        if o == 0 and not to:
            assert rew == 0.0  # a double death is worth 0 in reference mode
    assert any(o == 0 and not to for o, to in zip(pg["outcome"], pg["timeout"]))


def test_registry(tmp_path):
    class AlwaysBomb:
        def reset(self, seat, rng):
            self.seat = seat

        def act(self, state):
            return 5

    ev.register_agent("always_bomb", lambda cfg: AlwaysBomb())
    try:
        rep = ev.evaluate(_compose("agent=always_bomb", "opp=static", "games=4"), tmp_path)
        assert rep["summary"]["L"] == 4 and rep["summary"]["L_by_suicide"] == 4  # it blows itself up every time
    finally:
        del ev.AGENTS["always_bomb"]
    with pytest.raises(ValueError, match="unknown agent 'nope'"):
        ev.make_agent("nope", None)
    if "checkpoint" not in ev.AGENTS and importlib.util.find_spec(ev.PLUGINS["checkpoint"]) is None:
        with pytest.raises(ValueError, match="agent 'checkpoint' is not available"):
            ev.make_agent("checkpoint", None)


def test_mean_ci95():
    x = np.array([1.0, -1.0, -1.0, 1.0, -1.0])
    m, lo, hi = ev.mean_ci95(x)
    h = 1.96 * x.std(ddof=1) / np.sqrt(5)
    assert m == pytest.approx(-0.2) and lo == pytest.approx(-0.2 - h) and hi == pytest.approx(-0.2 + h)
    assert ev.mean_ci95(np.array([0.5])) == (0.5, 0.5, 0.5)
    line = ev.last_line({"W": 1, "L": 2, "T": 3, "mean_reward": -0.25, "ci95": [-0.5, 0.0]})
    assert line == "eval: W/L/T = 1/2/3, mean reward -0.250 (95% CI -0.500..0.000)"
    with pytest.raises(ValueError, match="games"):
        ev.evaluate(_compose("games=0"), "/nonexistent")


def test_died_by_own_hand():
    from pomrl.sim.ascii import parse
    from pomrl.sim.core import step

    # agent 0 at (3,3) between its own bomb (left) and agent 1's bomb (right), both exploding this step
    both = parse(
        """
        . . . . . . . .
        . . . . . . . .
        . . . # # . . .
        . . b 0 b . . .
        . . . # . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . 1
        bomb 3,2 owner=0 life=1 blast=2
        bomb 3,4 owner=1 life=1 blast=2
        """
    )
    assert ev.died_by_own_hand(both, 0, 0, 0)  # its own bomb alone kills it
    enemy_only = parse(
        """
        . . . . . . . .
        . . . . . . . .
        . . . # # . . .
        . . . 0 b . . .
        . . . # . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . 1
        bomb 3,4 owner=1 life=1 blast=2
        """
    )
    after = enemy_only.copy()
    step(after, 0, 0)
    assert after[ev_alive(0)] == 0  # it dies ...
    assert not ev.died_by_own_hand(enemy_only, 0, 0, 0)  # ... by the enemy's bomb
    flames = parse(
        """
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . 0 f . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . 1
        """
    )
    assert ev.died_by_own_hand(flames, 4, 0, 0)  # walking into flames
    assert not ev.died_by_own_hand(flames, 1, 0, 0)


def ev_alive(seat: int) -> int:
    from pomrl.sim.constants import A_ALIVE, AGENT_FIELDS, OFF_AGENTS

    return OFF_AGENTS + seat * AGENT_FIELDS + A_ALIVE


def test_demo_opponent_model_is_the_search_opponent_model():
    """One key: demo.opponent_model (as in training) sets the mcts agent's opponent model."""
    agent = ev.make_agent("mcts", _compose("agent=mcts", "rollouts=4", "demo.opponent_model=static"))
    assert (agent.search.opponent, agent.search.rollout_opponent) == ("static", "static")
    agent = ev.make_agent("mcts", _compose("agent=mcts", "opp=simple", "demo.opponent_model=${opp.name}"))
    assert agent.search.opponent == "simple"
    with pytest.raises(ValueError, match="trained during training only"):
        ev.make_agent("mcts", _compose("agent=mcts", "demo.opponent_model=learned"))
    assert "opponent_model" not in _compose()
