"""python -m pomrl.play: the Hydra entry (subprocess), GIFs, replays checked by pomrl.sim.conformance, the terminal
view, watching a saved replay, errors."""

from __future__ import annotations

import io
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from PIL import Image

from pomrl import evaluate as ev
from pomrl import play as pl
from pomrl.config import CONF_DIR
from pomrl.replay import load_replay
from pomrl.sim import conformance
from pomrl.sim.ascii import LEGEND

ROOT = Path(__file__).resolve().parents[1]
GAME_LINE = re.compile(r"^game 0: simple \(agent 0\) vs simple: (Win|Tie|Incomplete)\b.*agent reward [+-]\d$")


def _compose(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="play", overrides=list(overrides))


def _run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pomrl.play", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def _gif_frames(path: Path) -> int:
    with Image.open(path) as im:
        assert im.format == "GIF" and im.is_animated
        assert im.size == (8 * 32, 9 * 32)  # the board plus render_rgb's status bar
        return im.n_frames


def test_entry_point_writes_a_gif_and_a_conforming_replay(tmp_path):
    gif, rep = tmp_path / "g" / "game.gif", tmp_path / "game.jsonl.gz"
    p = _run(
        "agent=simple", "opp=simple", "seed=3", "ascii=false", "fps=0", "gif=g/game.gif", f"replay={rep}", cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    assert GAME_LINE.match(lines[0]), lines[0]
    assert re.match(r"^play: W/L/T = \d/\d/\d over 1 games$", lines[-1]), lines[-1]
    assert "\x1b[" not in p.stdout  # ascii=false: no redraws
    (ep,) = load_replay(rep)
    steps = len(ep["actions"])
    assert ep["record"]["steps"][-1]["done"] and ep["record"]["pomrl"]["seat"] == 0
    assert _gif_frames(gif) == steps + 1
    assert f"wrote g/game.gif ({steps + 1} frames)" in p.stdout
    assert conformance.main([str(rep)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g", "game.jsonl.gz"]  # Hydra leaves nothing behind


def test_mcts_without_checkpoint(tmp_path):
    """`agent=mcts opp=simple gif=... ascii=false` needs no checkpoint (short game, few rollouts here)."""
    out = io.StringIO()
    cfg = _compose("agent=mcts", "opp=simple", "rollouts=8", "max_steps=12", "ascii=false", f"gif={tmp_path}/m.gif")
    (rec,) = pl.play(cfg, out)
    assert rec["agents"] == ["mcts", "simple"] and rec["pomrl"]["rollouts"] == 8
    assert _gif_frames(tmp_path / "m.gif") == rec["length"] + 1
    assert conformance.replay_episode(rec)[2] is None


def test_terminal_view(tmp_path):
    out = io.StringIO()
    (rec,) = pl.play(_compose("max_steps=5", "fps=0", "seed=1", "opp=random"), out)
    text = out.getvalue()
    assert rec["length"] == 5 and rec["result"] == "Incomplete"
    frames = text.split(pl.CLEAR)[1:]
    assert len(frames) == 6  # the start and each step
    for t, frame in enumerate(frames):
        assert frame.startswith("pomrl.play  game 1/1  seed 1  start random_corners, ties paper\n")
        assert "agent 0 (blue): simple [agent]   agent 1 (red): random [opp]" in frame
        assert f"\nstep {t}\n" in frame and LEGEND in frame
        assert ("; last actions: agent0 " in frame) == (t > 0)
    assert "game 0: simple (agent 0) vs random: Incomplete: stopped after 5 steps" in frames[-1]


def test_seats_and_streams_follow_evaluate():
    """Game g of play is game g of pomrl.evaluate with the same seed (seat g % 2, same streams)."""
    recs = pl.play(_compose("agent=simple", "opp=random", "games=6", "seed=7", "ascii=false"), io.StringIO())
    res = ev.play_match(ev.BuiltinAgent("simple"), ev.BuiltinAgent("random"), 6, 7, "random_corners", "paper")
    assert [r["pomrl"]["seat"] for r in recs] == res["seat"].tolist() == [0, 1, 0, 1, 0, 1]
    assert [r["length"] for r in recs] == res["length"].tolist()
    for r, seat, o, reward in zip(recs, res["seat"], res["outcome"], res["reward"]):
        assert r["agents"][seat] == "simple"
        assert (r["winners"] == [seat]) == (o == 1) and (r["winners"] == [1 - seat]) == (o == -1)
        assert r["pomrl"]["paper_final_reward"][seat] == reward
    fixed = pl.play(_compose("opp=random", "games=2", "seed=7", "seat=1", "ascii=false"), io.StringIO())
    assert [r["pomrl"]["seat"] for r in fixed] == [1, 1]


def test_watch_a_saved_replay_gives_the_same_gif(tmp_path):
    out = io.StringIO()
    pl.play(_compose("games=2", "seed=5", "ascii=false", f"gif={tmp_path}/a.gif", f"replay={tmp_path}/r.jsonl"), out)
    watched = io.StringIO()
    eps = pl.watch_replay(_compose(f"replay_in={tmp_path}/r.jsonl", "fps=0", f"gif={tmp_path}/b.gif"), watched)
    assert len(eps) == 2
    for g in (0, 1):
        a, b = tmp_path / f"a_{g}.gif", tmp_path / f"b_{g}.gif"
        assert _gif_frames(a) == len(eps[g]["actions"]) + 1
        assert a.read_bytes() == b.read_bytes()
    text = watched.getvalue()
    assert text.count(pl.CLEAR) == sum(len(e["actions"]) + 1 for e in eps)
    assert re.search(r"^episode 1: simple vs simple: (Win|Tie)", text, re.M)


def test_replay_file_of_another_source_can_be_watched(data_dir, tmp_path):
    """A reference trace (no pomrl field) is a replay too."""
    out = io.StringIO()
    eps = pl.watch_replay(_compose(f"replay_in={data_dir}/static_vs_static.jsonl.gz", "ascii=false"), out)
    assert len(eps) == 2
    assert out.getvalue().splitlines()[0] == (
        "episode 0: static vs static: Tie (timeout) at step 800; rewards [-1, -1] (reference ties)"
    )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("agent=nobody",), "unknown agent 'nobody'"),
        (("opp=nobody",), "unknown opponent 'nobody'"),
        (("max_steps=0",), "max_steps: expected an integer in [1, 800]"),
        (("seat=2",), "seat: expected alternate, 0 or 1"),
        (("replay_in=/nonexistent/r.jsonl",), "replay /nonexistent/r.jsonl: no such file"),
    ],
)
def test_bad_input_is_a_one_line_error(tmp_path, args, needle):
    p = _run(*args, "ascii=false", f"gif={tmp_path}/x.gif")
    assert p.returncode != 0
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], p.stderr
    assert not (tmp_path / "x.gif").exists()


def test_make_play_overrides_compose():
    """`make play CKPT=... GIF=... opp=static k=3 rollouts=150 seed=1` passes these overrides."""
    cfg = _compose(
        "agent=checkpoint", "ckpt=runs/x/last.pt", "gif=g.gif", "opp=static", "k=3", "rollouts=150", "seed=1"
    )
    assert cfg.ckpt == "runs/x/last.pt" and cfg.opp.name == "static" and cfg.demo.rollouts == 150


def test_gif_path():
    assert pl.gif_path("/tmp/pomrl_gif_path/g.gif", 0, 1) == Path("/tmp/pomrl_gif_path/g.gif")
    assert pl.gif_path("/tmp/pomrl_gif_path/g.gif", 3, 4) == Path("/tmp/pomrl_gif_path/g_3.gif")
    assert np.all([pl.gif_path("/tmp/pomrl_gif_path/x", g, 2).suffix == ".gif" for g in (0, 1)])


def test_checkpoint_agent(tmp_path):
    """agent=checkpoint ckpt=PATH (the Makefile's `make play CKPT=...`): an untrained network saved as a checkpoint
    plays, and its replay conforms. Skipped while the training room's checkpoint agent is not there."""
    pytest.importorskip("pomrl.a3c.checkpoint_agent")
    from pomrl.checkpoint import save_checkpoint
    from pomrl.models import make_actor_critic

    model = make_actor_critic(None)
    payload = {"model": model.state_dict(), "optimizer": {}, "counters": {"frames": 0}, "config": {"model": {}}}
    ckpt = save_checkpoint(tmp_path / "last.pt", payload)
    out = io.StringIO()
    cfg = _compose(
        "agent=checkpoint", f"ckpt={ckpt}", "opp=static", "max_steps=10", "ascii=false", f"gif={tmp_path}/c.gif"
    )
    (rec,) = pl.play(cfg, out)
    assert rec["agents"] == ["checkpoint", "static"] and rec["pomrl"]["ckpt"] == str(ckpt)
    assert _gif_frames(tmp_path / "c.gif") == rec["length"] + 1
    assert conformance.replay_episode(rec)[2] is None
    with pytest.raises(ValueError, match="agent=checkpoint needs ckpt"):
        pl.play(_compose("agent=checkpoint", "ascii=false"), io.StringIO())
