"""The batched checkpoint evaluation: game for game what play_match gives one game at a time; pomrl.evaluate's
agent=checkpoint uses it, and the training run's evaluation (run_evaluation) gives the same numbers."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from pomrl import evaluate as ev
from pomrl.a3c.checkpoint_agent import CheckpointAgent, choose_actions, play_policy_batched
from pomrl.a3c.runner import eval_lines_of, run_evaluation
from pomrl.a3c.shared import SharedAdam
from pomrl.checkpoint import FINAL, LAST, find_checkpoint, load_checkpoint, load_policy, save_checkpoint
from pomrl.config import CONF_DIR
from pomrl.models import make_actor_critic

PER_GAME = ("outcome", "timeout", "length", "reward", "seat", "agent_suicide", "opp_suicide", "agent_kill")


@pytest.fixture(scope="module")
def ckpt_dir(tmp_path_factory):
    """A run directory with a last.pt of an untrained network (seeded)."""
    d = tmp_path_factory.mktemp("run")
    torch.manual_seed(3)
    model = make_actor_critic({"compute_dtype": "float32"})
    opt = SharedAdam(model.share_memory().parameters())
    cfg = {"model": {"name": "paper", "compute_dtype": "float32"}, "opp": {"name": "static"}}
    payload = {"model": model.state_dict(), "optimizer": opt.state_dict(), "counters": {"frames": 7}, "config": cfg}
    save_checkpoint(d / LAST, payload)
    return d


def test_choose_actions_is_searchsorted_on_the_cdf():
    rng = np.random.default_rng(0)
    p = rng.dirichlet(np.ones(6), size=50)
    u = rng.random(50)
    u[:3] = [0.0, 1 - 1e-12, float(np.cumsum(p[2])[1] / p[2].sum())]  # ends and an exact cdf value
    want = [min(np.searchsorted(np.cumsum(r), x * r.sum(), side="right"), 5) for r, x in zip(p, u)]
    assert choose_actions(p, u).tolist() == want
    assert choose_actions(p, None).tolist() == p.argmax(1).tolist()


@pytest.mark.parametrize("opp", ["static", "simple"])
@pytest.mark.parametrize("sample", [False, True])
def test_batched_games_equal_one_at_a_time(ckpt_dir, opp, sample):
    agent = CheckpointAgent(str(ckpt_dir), sample=sample)
    one = ev.play_match(agent, ev.BuiltinAgent(opp), 6, 2, "random_corners", "paper")
    batched = agent.play_games(opp, 6, 2, "random_corners", "paper")
    for k in PER_GAME:
        assert one[k].tolist() == batched[k].tolist(), k
    assert one["agent_moves"] == batched["agent_moves"] == one["length"].sum()


def test_stop_interrupts_the_batched_games(ckpt_dir):
    calls = []
    res = play_policy_batched(
        load_policy(ckpt_dir), "static", 4, 0, "random_corners", "paper", stop=lambda: calls.append(1) or len(calls) > 3
    )
    assert res is None and len(calls) == 4


def _compose(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="evaluate", overrides=list(overrides))


def test_run_evaluation_equals_pomrl_evaluate(ckpt_dir, tmp_path):
    """The in-run evaluation of the checkpoint's weights == python -m pomrl.evaluate on the run dir, both modes."""
    data = load_checkpoint(ckpt_dir / LAST)
    cfg = {
        "eval_games": 6,
        "eval_seed": 0,
        "eval_modes": ["greedy", "sample"],
        "opp": {"name": "simple"},
        "env": {"start_mode": "random_corners", "tie_mode": "paper"},
        "model": data["config"]["model"],
    }
    entry = run_evaluation(cfg, data["model"], lambda: False, ckpt_dir)
    assert entry["final"] and entry["games"] == 6 and entry["seed"] == 0
    for mode in ("greedy", "sample"):
        overrides = entry[mode]["command"].split()[3:]  # after "python -m pomrl.evaluate"
        assert f"ckpt={ckpt_dir}" in overrides and f"policy_mode={mode}" in overrides and "seed=0" in overrides
        rep = ev.evaluate(_compose(*overrides), tmp_path / mode)
        for k in ("W", "L", "T", "mean_reward", "ci95", "kills", "suicides", "mean_length", "by_seat"):
            assert rep["summary"][k] == entry[mode][k], (mode, k)
        assert rep["policy_mode"] == mode
    lines = eval_lines_of(entry)
    assert lines[0].startswith("eval (sample): W/L/T = ") and lines[-1] == ev.last_line(entry["greedy"])
    # the first of eval_modes gives the contract line (the recipe evaluates its sampled policy first)
    lines = eval_lines_of(dict(entry, modes=["sample", "greedy"]))
    assert lines == [ev.last_line(entry["greedy"], "eval (greedy)"), ev.last_line(entry["sample"])]


def test_find_checkpoint_prefers_final_and_errors_in_one_line(ckpt_dir, tmp_path):
    assert find_checkpoint(ckpt_dir) == ckpt_dir / LAST
    (tmp_path / FINAL).write_bytes((ckpt_dir / LAST).read_bytes())
    (tmp_path / LAST).write_bytes(b"")
    assert find_checkpoint(tmp_path) == tmp_path / FINAL
    empty = tmp_path / "empty"
    empty.mkdir()
    for bad, needle in ((empty, "neither final.pt nor last.pt"), (tmp_path / "nope", "no such file or run directory")):
        with pytest.raises(ValueError, match=needle) as e:
            find_checkpoint(bad)
        assert "\n" not in str(e.value)


def test_checkpoint_agent_bad_ckpt_or_mode_is_one_line(tmp_path):
    for overrides, needle in (
        ([f"ckpt={tmp_path / 'missing'}"], "no such file or run directory"),
        ([f"ckpt={tmp_path}"], "neither final.pt nor last.pt"),
        ([f"ckpt={tmp_path}", "policy_mode=argmax"], "policy_mode must be greedy | sample"),
        ([f"ckpt={tmp_path / 'missing'}", "temperature=0"], "temperature must be a finite number > 0, got 0"),
        ([f"ckpt={tmp_path / 'missing'}", "temperature=-1.5"], "temperature must be a finite number > 0"),
        ([f"ckpt={tmp_path / 'missing'}", "temperature=inf"], "temperature must be a finite number > 0"),
    ):
        with pytest.raises(ValueError, match=needle) as e:
            ev.make_agent("checkpoint", _compose("agent=checkpoint", *overrides))
        assert "\n" not in str(e.value)


def test_temperature_divides_the_logits_and_leaves_greedy_alone(ckpt_dir):
    """probs at temperature T == softmax(logits / T) == p^(1/T) renormalised; T = 1 is the trained policy;
    the greedy policy and its games do not depend on T; a sharper sampled policy plays other games."""
    from pomrl.sim.constants import STATE_SIZE
    from pomrl.sim.generate import reset
    from pomrl.sim.rng import make_rngs

    rngs = make_rngs(5, 4)
    states = np.zeros((4, STATE_SIZE), dtype=np.int16)
    for g in range(4):
        reset(states[g], rngs[g], 1)
    base = load_policy(ckpt_dir).probs(states, np.array([0, 1, 0, 1])).double()
    for t in (0.5, 2.0):
        got = load_policy(ckpt_dir, temperature=t).probs(states, np.array([0, 1, 0, 1])).double()
        want = base ** (1 / t) / (base ** (1 / t)).sum(-1, keepdim=True)
        torch.testing.assert_close(got, want, rtol=1e-4, atol=1e-6)
        assert not torch.allclose(got, base, atol=1e-3)  # an untrained network is not uniform: T matters
    greedy = [
        CheckpointAgent(str(ckpt_dir), temperature=t).play_games("static", 6, 2, "random_corners", "paper")
        for t in (1.0, 0.3)
    ]
    assert greedy[0]["outcome"].tolist() == greedy[1]["outcome"].tolist()
    assert greedy[0]["length"].tolist() == greedy[1]["length"].tolist()
    sampled = [CheckpointAgent(str(ckpt_dir), sample=True, temperature=t) for t in (1.0, 0.3)]
    games = [a.play_games("static", 6, 2, "random_corners", "paper") for a in sampled]
    assert games[0]["length"].tolist() != games[1]["length"].tolist()


def test_evaluate_reports_the_temperature(ckpt_dir, tmp_path):
    cfg = _compose("agent=checkpoint", f"ckpt={ckpt_dir}", "policy_mode=sample", "temperature=0.5", "games=2")
    rep = ev.evaluate(cfg, tmp_path)
    assert rep["temperature"] == 0.5 and rep["policy_mode"] == "sample"
    assert (
        ev.evaluate(_compose("agent=checkpoint", f"ckpt={ckpt_dir}", "policy_mode=sample", "games=2"), tmp_path)[
            "temperature"
        ]
        == 1.0
    )
    # the greedy policy plays the argmax whatever the temperature (test above): its report names none
    greedy = ev.evaluate(_compose("agent=checkpoint", f"ckpt={ckpt_dir}", "temperature=0.5", "games=2"), tmp_path)
    assert greedy["policy_mode"] == "greedy" and greedy["temperature"] is None
