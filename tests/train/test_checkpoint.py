"""Checkpoints (atomic, validated), the shared optimiser, the metrics window and CSV, and load_policy."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pomrl.a3c.metrics import COLUMNS, CSVWriter, EpisodeWindow, read_metrics
from pomrl.a3c.shared import SharedAdam, push_gradients
from pomrl.checkpoint import load_checkpoint, load_policy, save_checkpoint
from pomrl.models import make_actor_critic
from pomrl.sim.batch import new_batch, reset_batch
from pomrl.sim.constants import OFF_STEP
from pomrl.sim.core import step
from pomrl.sim.rng import make_rngs


def payload(model, opt, frames=123):
    return {
        "model": model.state_dict(),
        "optimizer": opt.state_dict(),
        "counters": {"frames": frames, "episodes": 4, "updates": 5, "wall_s": 6.0, "segment": 0, "metrics": {}},
        "config": {"model": {"name": "paper"}, "k": 1},
        "rng": {"torch": torch.get_rng_state(), "seed": 0, "segment": 0},
    }


def test_checkpoint_round_trip_and_bad_files(tmp_path):
    model = make_actor_critic()
    opt = SharedAdam(model.parameters())
    path = save_checkpoint(tmp_path / "last.pt", payload(model, opt))
    assert [p.name for p in tmp_path.iterdir()] == ["last.pt"]  # no temp file left behind
    data = load_checkpoint(path)
    assert data["counters"]["frames"] == 123
    fresh = make_actor_critic()
    fresh.load_state_dict(data["model"])
    assert all(torch.equal(a, b) for a, b in zip(model.parameters(), fresh.parameters()))

    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ValueError, match=r"truncated\.pt: unreadable") as e:
        load_checkpoint(truncated)
    assert "\n" not in str(e.value)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(ValueError, match=r"foreign\.pt: not a pomrl training checkpoint"):
        load_checkpoint(foreign)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint at all")
    with pytest.raises(ValueError, match=r"junk\.pt: unreadable"):
        load_checkpoint(junk)
    with pytest.raises(ValueError, match="no such file"):
        load_checkpoint(tmp_path / "missing.pt")


def test_shared_adam_state_is_shared_and_survives_a_reload():
    model = make_actor_critic().share_memory()
    opt = SharedAdam(model.parameters(), lr=1e-3)
    for state in opt.state.values():
        assert all(t.is_shared() for t in state.values())
    local = make_actor_critic()
    local.load_state_dict(model.state_dict())
    before = [p.detach().clone() for p in model.parameters()]
    for _ in range(3):
        local.zero_grad(set_to_none=True)
        td = local(_obs_td())
        (td["state_value"].sum() + td["logits"].sum()).backward()
        push_gradients(local, model)  # fresh grad tensors each time: re-pointed
        opt.step()
    assert any(not torch.equal(a, b) for a, b in zip(before, model.parameters()))
    assert {float(s["step"]) for s in opt.state.values()} == {3.0}
    again = SharedAdam(make_actor_critic().share_memory().parameters())
    again.load_state_dict(opt.state_dict())
    for state in again.state.values():
        assert all(t.is_shared() for t in state.values() if torch.is_tensor(t))
        assert float(state["step"]) == 3.0


def _obs_td():
    from tensordict import TensorDict

    g = torch.Generator().manual_seed(0)
    return TensorDict(observation=torch.rand(4, 28, 8, 8, generator=g), batch_size=[4])


def test_episode_window_and_csv_append(tmp_path):
    w = EpisodeWindow(3)
    assert np.isnan(w.stats()["kill_rate"]) and w.stats()["episodes"] == 0
    # (reward, outcome, suicide, length, kill, discounted return)
    w.add(np.array([[1.0, 1, 0, 10, 1, 0.9], [-1.0, -1, 1, 20, 0, -0.8]]))
    w.add(np.array([[-1.0, 0, 0, 800, 1, -0.5], [-1.0, -1, 1, 30, 0, -0.7]]))  # the first drops out of the window
    s = w.stats()
    assert s["episodes"] == 4
    assert s["reward_mean"] == pytest.approx(-1.0)
    assert (s["win_rate"], s["loss_rate"], s["tie_rate"]) == (0.0, pytest.approx(2 / 3), pytest.approx(1 / 3))
    assert s["suicide_rate"] == pytest.approx(2 / 3) and s["episode_len"] == pytest.approx(850 / 3)
    assert s["kill_rate"] == pytest.approx(1 / 3) and s["discounted_return"] == pytest.approx(-2.0 / 3)
    path = tmp_path / "metrics.csv"
    out = CSVWriter(path)
    out.write({"frames": 10, "train/reward_mean": 0.5})
    out.close()
    out = CSVWriter(path)
    out.write({"frames": 20})
    out.close()
    m = read_metrics(path)
    assert list(m) == COLUMNS and m["frames"].tolist() == [10.0, 20.0]
    assert m["train/reward_mean"][0] == 0.5 and np.isnan(m["train/reward_mean"][1])
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="columns differ"):
        CSVWriter(path)
    assert path.read_text() == "a,b\n1,2\n"  # a refused file is left as it was
    # a file of an older version (fewer columns) gets this version's header, its rows kept
    old_columns = [c for c in COLUMNS if c != "train/reward_mean"]
    path.write_text(",".join(old_columns) + "\n" + ",".join("7" if c == "frames" else "" for c in old_columns) + "\n")
    out = CSVWriter(path)
    out.write({"frames": 30, "train/reward_mean": 0.25})
    out.close()
    m = read_metrics(path)
    assert list(m) == COLUMNS and m["frames"].tolist() == [7.0, 30.0] and not path.with_name("metrics.csv.tmp").exists()
    assert np.isnan(m["train/reward_mean"][0]) and m["train/reward_mean"][1] == 0.25
    bad = ",".join(old_columns) + "\n" + ",".join(["1"] * (len(old_columns) + 1)) + "\n"  # one cell too many
    path.write_text(bad)
    with pytest.raises(ValueError, match="a row has more cells than its header"):
        CSVWriter(path)
    assert path.read_text() == bad and not path.with_name("metrics.csv.tmp").exists()


def test_load_policy_acts_on_states_greedy_and_sampled(tmp_path):
    torch.manual_seed(0)
    model = make_actor_critic()
    save_checkpoint(tmp_path / "last.pt", payload(model, SharedAdam(model.share_memory().parameters())))
    greedy = load_policy(tmp_path)  # a run dir means its last.pt
    states = new_batch(5)
    reset_batch(states, make_rngs(3, 5), np.ones(5, dtype=np.bool_), 1)
    seats = np.array([0, 1, 0, 1, 0])
    a1 = greedy(states, seats)
    assert a1.shape == (5,) and a1.dtype == np.int64 and ((a1 >= 0) & (a1 < 6)).all()
    probs = load_policy(tmp_path / "last.pt").probs(states, seats)
    assert torch.equal(torch.from_numpy(a1), probs.argmax(-1))
    assert torch.allclose(probs.sum(-1), torch.ones(5))
    # the same states again from a fresh policy give the same greedy actions (trackers restart at step 0)
    assert (load_policy(tmp_path)(states, seats) == a1).all()
    # one step later the trackers follow the game, and the step counter advanced
    nxt = states.copy()
    for b in range(5):
        step(nxt[b], 0, 0)
    assert (nxt[:, OFF_STEP] == 1).all()
    greedy(nxt, seats)
    sampler = load_policy(tmp_path, greedy=False, seed=1)
    draws = np.stack([sampler(states, seats) for _ in range(40)])
    assert len(np.unique(draws)) > 1  # an untrained policy is close to uniform: sampling varies
    again = load_policy(tmp_path, greedy=False, seed=1)
    assert (np.stack([again(states, seats) for _ in range(40)]) == draws).all()  # seeded
