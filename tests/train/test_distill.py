"""pomrl.distill (a filtered teacher taught to a student that acts without the filter) and the danger planes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from train_helpers import compose_cfg

from pomrl.a3c.config import validate_train_config
from pomrl.agents.safe_random import T_MAX, danger_timeline
from pomrl.checkpoint import load_checkpoint, load_policy, save_checkpoint
from pomrl.distill import DaggerGames, distill_loss, make_student, policy_logits
from pomrl.features.danger import DANGER_PLANES_MAX, danger_planes
from pomrl.models import make_actor_critic, model_options
from pomrl.sim.constants import NCELLS

TEACHER_CFG = {"action_filter": "safe", "compute_dtype": "float32"}


def _states(n: int = 64, steps: int = 12) -> np.ndarray:
    """States of random games vs Static after ``steps`` random moves (bombs and flames around)."""
    from pomrl.envs import MiniPommermanEnv

    env = MiniPommermanEnv(num_envs=n, opponent="static", seed=5)
    td = env.reset()
    gen = torch.Generator().manual_seed(1)
    for _ in range(steps):
        td.set("action", torch.randint(0, 6, (n,), generator=gen))
        _, td = env.step_and_maybe_reset(td)
    return td["state"].numpy()


def test_danger_planes_are_the_danger_timeline_cell_by_cell():
    states = _states()
    planes = danger_planes(states, DANGER_PLANES_MAX)
    assert planes.shape == (len(states), DANGER_PLANES_MAX, 8, 8) and planes.dtype == np.float32
    assert planes.any()  # some bombs or flames in the sample
    scratch = [np.empty(NCELLS, np.int16) for _ in range(3)]
    deadly, blocked = np.empty(T_MAX, np.uint64), np.empty(T_MAX, np.uint64)
    for b, s in enumerate(states):
        danger_timeline(s, *scratch, deadly, blocked)
        for k in range(DANGER_PLANES_MAX):
            cells = {q for q in range(NCELLS) if (int(deadly[k + 1]) >> q) & 1}
            assert {r * 8 + c for r, c in zip(*np.nonzero(planes[b, k]), strict=True)} == cells


def test_a_fresh_bomb_shows_in_the_plane_of_the_step_it_explodes():
    from pomrl.sim.constants import B_COL, B_LIFE, B_ROW, OFF_BOMBS, OFF_NBOMBS
    from pomrl.sim.core import new_workspace, step_ws
    from pomrl.sim.generate import reset
    from pomrl.sim.rng import make_rngs

    s = np.zeros_like(_states(1, 0)[0])
    reset(s, make_rngs(3, 1)[0], 0)
    step_ws(s, 5, 0, new_workspace())  # player 0 lays a bomb
    assert s[OFF_NBOMBS] == 1
    life, cell = int(s[OFF_BOMBS + B_LIFE]), (int(s[OFF_BOMBS + B_ROW]), int(s[OFF_BOMBS + B_COL]))
    planes = danger_planes(s[None], DANGER_PLANES_MAX)[0]
    assert not planes[: life - 1].any()  # nothing is deadly before it explodes
    for k in range(life - 1, life + 2):  # the blast, then its flames' two more states
        assert planes[k][cell] == 1.0
    assert not planes[life + 2 :].any()


def test_the_model_reads_the_danger_planes_and_training_accepts_them():
    model = make_actor_critic({"danger_planes": 3, "compute_dtype": "float32"})
    td = model.get_policy_operator()(_td(torch.zeros(2, 31, 8, 8)))
    assert td["logits"].shape == (2, 6)
    for bad in (16, -1, True, 1.5):
        with pytest.raises(ValueError, match="danger_planes"):
            model_options({"danger_planes": bad})
    validate_train_config(compose_cfg("model.danger_planes=2"))  # the training env emits them (test_finetune.py)


def _td(obs):
    from tensordict import TensorDict

    return TensorDict({"observation": obs}, batch_size=obs.shape[:1])


def test_the_student_starts_as_the_teachers_unfiltered_policy():
    torch.manual_seed(0)
    teacher = make_actor_critic(TEACHER_CFG)
    student, cfg = make_student(teacher, TEACHER_CFG, 4)
    assert cfg["action_filter"] == "none" and cfg["danger_planes"] == 4
    obs = torch.rand(5, 28, 8, 8)
    extra = torch.rand(5, 4, 8, 8)  # the new planes' weights start at zero
    torch.testing.assert_close(policy_logits(student, torch.cat([obs, extra], 1)), policy_logits(teacher, obs))


def test_the_hinge_pushes_unsafe_logits_below_the_margin_faster_than_the_cross_entropy_alone():
    safe = torch.tensor([[True, True, False, True, False, True]] * 8)
    target = safe.float() / safe.float().sum(-1, keepdim=True)
    results = {}
    for margin in (0.0, 6.0):
        z = torch.zeros(8, 6, requires_grad=True)
        opt = torch.optim.Adam([z], lr=0.05)
        for _ in range(100):
            loss, ce, hinge, unsafe = distill_loss(z, target, safe, margin)
            opt.zero_grad()
            loss.backward()
            opt.step()
        results[margin] = unsafe.item()
        if margin:
            gap = torch.logsumexp(z.detach().masked_fill(~safe, -torch.inf), -1, keepdim=True) - z.detach()
            assert (gap[~safe] >= margin - 0.1).all()
            assert hinge.item() < 0.05
    assert results[6.0] < results[0.0] / 3  # measured: 0.0018 vs 0.0095 after 100 steps


def test_collected_states_carry_the_teachers_policy_within_the_filter():
    torch.manual_seed(0)
    teacher = make_actor_critic(TEACHER_CFG)
    student, _ = make_student(teacher, TEACHER_CFG, 2)
    cfg = {"seed": 0, "num_envs": 16, "env": {}}
    games = DaggerGames(cfg, "static", 2, capacity=400)
    stats = games.collect(400, teacher, student, 1.0, 0.0, np.random.default_rng(0))
    assert games.size == 400 and set(stats) == {"collect_reward", "collect_suicide"}
    assert games.obs.shape[1] == 30
    assert (~games.safe).any(-1).all()  # keep_quiet=0: only states with an unsafe action are kept
    assert (games.target[~games.safe] == 0).all()
    np.testing.assert_allclose(games.target.sum(-1), 1.0, rtol=1e-5)


def _teacher_file(tmp_path: Path) -> Path:
    torch.manual_seed(0)
    model = make_actor_critic(TEACHER_CFG)
    config = {"model": TEACHER_CFG, "opp": {"name": "static"}}
    return save_checkpoint(
        tmp_path / "teacher.pt", {"kind": "model", "model": model.state_dict(), "counters": {}, "config": config}
    )


def _distill(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pomrl.distill", *args], cwd=cwd, capture_output=True, text=True, timeout=600
    )


def test_a_tiny_distillation_writes_its_run_and_evaluate_replays_its_games(tmp_path):
    teacher = _teacher_file(tmp_path)
    run = tmp_path / "run"
    p = _distill(
        f"teacher={teacher}", "rounds=2", "states_per_round=200", "steps_per_round=3", "batch_size=32",
        "num_envs=16", "eval_games=4", "round_eval_games=2", "model.danger_planes=3", f"hydra.run.dir={run}",
        cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert p.stderr.strip().splitlines()[-1].startswith("eval: W/L/T = ")
    rows = (run / "metrics.csv").read_text().splitlines()
    assert rows[0].startswith("round,wall_s,frames,states") and len(rows) == 4 and rows[-1].startswith(",")
    entry = json.loads((run / "eval.json").read_text())
    assert entry["modes"] == ["sample", "greedy"] and entry["action_filter"] == "none"
    data = load_checkpoint(run / "final.pt", kinds=("model",))
    assert data["config"]["model"]["action_filter"] == "none" and data["config"]["model"]["danger_planes"] == 3
    assert load_policy(run).danger_planes == 3
    out = subprocess.run(
        [sys.executable, "-m", "pomrl.evaluate", "agent=checkpoint", f"ckpt={run}", "opp=static", "games=4",
         "policy_mode=sample", f"hydra.run.dir={tmp_path / 'ev'}"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    s = entry["sample"]
    assert f"W/L/T = {s['W']}/{s['L']}/{s['T']}" in out.stdout.strip().splitlines()[-1]
    from pomrl.ship import ship

    card = json.loads(ship(run, "student", out=tmp_path / "models", log=lambda _: None).read_text())
    assert card["train_command"].startswith("python -m pomrl.distill teacher=")
    assert card["teacher"] == {"path": str(teacher), "train_command": None}  # a bare checkpoint file: no run records
    assert card["eval"]["played_by"] == "the training run (eval.json)"  # eval.json is of final.pt's weights


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["teacher=nowhere"], "checkpoint nowhere: no such file or run directory"),
        ([], "teacher=<run dir or checkpoint> is required"),
        (["teacher=T", "model.danger_planes=16"], "model.danger_planes must be an integer in 0..15"),
        (["teacher=T", "keep_quiet=2"], "keep_quiet must be a number in [0.0, 1.0]"),
        (
            ["teacher=T", "model=x"],
            "model is a section of the distill config, not a value: set one of its keys (model.danger_planes=)",
        ),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, args, message):
    teacher = _teacher_file(tmp_path)
    args = [a.replace("teacher=T", f"teacher={teacher}") for a in args]
    p = _distill(*args, f"hydra.run.dir={tmp_path / 'runs' / 'x'}", cwd=tmp_path)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pomrl.distill: error: ") and message in lines[0]
    assert not (tmp_path / "runs").exists()


DEMO = {"rollouts": 12, "depth": 10, "c": 1.4142135623730951, "opponent_model": "simple", "action_filter": "safe"}


def _game_states(n: int = 24):
    from pomrl.envs.games import make_games, reset_games, step_restart_games

    g = make_games(n, "simple", "random_corners", "paper", seed=3, safe_mask=True)
    out = reset_games(g)
    rng = np.random.default_rng(0)
    for _ in range(10):
        out = step_restart_games(g, rng.integers(0, 6, n))  # as DaggerGames.collect plays: every state has a move
    return out.state.copy(), out.seat.copy(), out.safe_mask.copy()


def test_a_search_teachers_labels_do_not_depend_on_its_thread_count():
    from pomrl.distill import SearchTeacher

    states, seats, _ = _game_states()
    rows = np.arange(3, 24, 2)
    labels = []
    for threads in (1, 2, 3):
        teacher = SearchTeacher({**DEMO, "target": "visits", "threads": threads}, "paper", 24, seed=11)
        labels.append([teacher.label(states, seats, rows), teacher.label(states, seats, rows)])
    for other in labels[1:]:
        for (m0, t0), (m1, t1) in zip(labels[0], other, strict=True):
            np.testing.assert_array_equal(m0, m1)
            np.testing.assert_array_equal(t0, t1)
    (m_a, _), (m_b, _) = labels[0]
    assert (m_a != m_b).any()  # each slot's stream advances: a second search of the same states draws anew


def test_a_search_teachers_moves_are_safe_and_its_targets_are_the_move_or_the_visits():
    from pomrl.distill import SearchTeacher

    states, seats, safe = _game_states()
    assert (~safe).any()  # some actions here are proven fatal
    rows = np.arange(24)
    moves, onehot = SearchTeacher({**DEMO, "target": "action", "threads": 2}, "paper", 24, seed=4).label(
        states, seats, rows
    )
    assert safe[rows, moves].all()  # the root filter: the searched move is never an unsafe action
    np.testing.assert_array_equal(onehot, np.eye(6, dtype=np.float32)[moves])
    _, visits = SearchTeacher({**DEMO, "target": "visits", "threads": 2}, "paper", 24, seed=4).label(
        states, seats, rows
    )
    np.testing.assert_allclose(visits.sum(-1), 1.0, rtol=1e-6)
    assert (visits[~safe] == 0).all()  # the filtered root never visits an unsafe action
    np.testing.assert_array_equal(visits[rows, moves], visits.max(-1))  # robust child, same seed: most visited


def test_collected_states_under_a_search_teacher_keep_every_state_it_searched():
    from pomrl.distill import SearchTeacher

    torch.manual_seed(0)
    student = make_actor_critic({"danger_planes": 2, "compute_dtype": "float32"})
    teacher = SearchTeacher({**DEMO, "target": "action", "threads": 2}, "paper", 8, seed=0)
    games = DaggerGames({"seed": 0, "num_envs": 8, "env": {}}, "simple", 2, capacity=160)
    games.collect(80, teacher, student, 0.0, 0.0, np.random.default_rng(0))  # the teacher plays every game
    assert games.size == 80 and games.frames == 80  # keep_quiet=0, yet every searched state is kept
    assert games.safe[np.arange(80), games.target[:80].argmax(-1)].all()
    np.testing.assert_array_equal(games.target[:80].sum(-1), 1.0)
    games.collect(80, teacher, student, 1.0, 0.0, np.random.default_rng(1))  # the student plays: unsafe states only
    assert games.size == 160 and (~games.safe[80:]).any(-1).all()


def test_a_tiny_distillation_from_a_search_teacher_runs_and_records_it(tmp_path):
    run = tmp_path / "run"
    p = _distill(
        "teacher=mcts", "opp=simple", "rounds=2", "states_per_round=64", "steps_per_round=2", "batch_size=16",
        "num_envs=8", "eval_games=2", "round_eval_games=0", "eval_modes=[sample]", "demo.rollouts=8",
        "demo.depth=6", "model.danger_planes=2", f"hydra.run.dir={run}", cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert p.stderr.strip().splitlines()[-1].startswith("eval: W/L/T = ")
    data = load_checkpoint(run / "final.pt", kinds=("model",))
    assert data["config"]["opp"] == {"name": "simple"} and data["config"]["teacher"] == "mcts"
    assert data["config"]["model"]["danger_planes"] == 2 and data["config"]["model"]["action_filter"] == "none"
    assert "opp: simple" in (run / "config.yaml").read_text()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["teacher=mcts"], "teacher=mcts needs opp=<opponent>"),
        (["teacher=mcts", "opp=simple", "demo.target=soft"], "demo.target must be one of ['action', 'visits']"),
        (["teacher=mcts", "opp=simple", "demo.opponent_model=learned"], "demo.opponent_model must be one of"),
        (["teacher=mcts", "opp=simple", "demo.threads=0"], "demo.threads must be an integer >= 1"),
        (["teacher=mcts", "opp=simple", "demo.rollouts=0"], "rollouts"),
        (["teacher=mcts", "opp=simple", "init=nowhere"], "checkpoint nowhere: no such file or run directory"),
    ],
)
def test_bad_search_teacher_input_is_one_line_and_writes_nothing(tmp_path, args, message):
    p = _distill(*args, f"hydra.run.dir={tmp_path / 'runs' / 'x'}", cwd=tmp_path)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pomrl.distill: error: ") and message in lines[0], lines
    assert not (tmp_path / "runs").exists()
