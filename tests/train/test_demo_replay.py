"""algo.demo_replay: the shared ring buffer of demonstrations (exact packing, the demonstrators' pairs, wrap-around,
planner-step mask, several writer processes), the replay term in a model-free update, the weight schedule, a tiny
run with its resume, and bad values."""

from __future__ import annotations

import math
import multiprocessing as mp
import re

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from train_helpers import TINY, compose_cfg, train_cli

from pomrl.a3c.config import validate_train_config
from pomrl.a3c.demo_replay import (
    CELL_PLANES,
    DemoReplay,
    make_demo_replay,
    pack_observations,
    replay_weight,
    unpack_observations,
)
from pomrl.a3c.metrics import read_metrics
from pomrl.a3c.worker import NEXT_KEYS, collect_window, step_keys
from pomrl.envs import make_env
from pomrl.features.planes import P_BOMB_BLAST, P_BOMB_LIFE, P_FLAME_LIFE, P_TIME
from pomrl.mcts import UCTDemonstrator
from pomrl.models import make_actor_critic
from pomrl.objectives import a3c_loss, make_a3c_losses
from stub_actors import ConstantActor


def random_play_observations(games: int = 8, steps: int = 120, seed: int = 0) -> torch.Tensor:
    """Observations of ``games`` games of uniformly random play against a random opponent (bombs, flames,
    power-ups, deaths and resets all show up)."""
    env = make_env(num_envs=games, opponent="random", seed=seed)
    gen = torch.Generator().manual_seed(seed)
    td = env.reset()
    obs = []
    for _ in range(steps):
        obs.append(td["observation"].clone())
        td["action"] = torch.randint(0, 6, (games,), generator=gen)
        _, td = env.step_and_maybe_reset(td)
    env.close()
    return torch.cat(obs)


def rows(n: int, first_action: int = 0) -> TensorDict:
    """``n`` packable fake pairs whose observation encodes the action (bomb-life plane = action / 10)."""
    actions = torch.arange(first_action, first_action + n) % 6
    obs = torch.zeros(n, 28, 8, 8)
    obs[:, P_BOMB_LIFE, 0, 0] = (actions.double() / 10).float()
    obs[:, P_TIME] = (torch.arange(first_action, first_action + n).double() / 800).float().view(n, 1, 1)
    return TensorDict(observation=obs, expert_action=actions, batch_size=[n])


def stored(replay: DemoReplay) -> TensorDict:
    """The filled slots of the buffer, in slot order, observations unpacked."""
    data = replay.buffer.storage[: len(replay)]
    return TensorDict(
        observation=unpack_observations(data["cells"], data["consts"]),
        expert_action=data["expert_action"],
        batch_size=[len(replay)],
    )


def test_observations_pack_exactly():
    obs = random_play_observations()
    for p in (P_BOMB_LIFE, P_BOMB_BLAST, P_FLAME_LIFE, P_TIME):  # the planes that are not 0/1 do show up
        assert ((obs[:, p] > 0) & (obs[:, p] < 1)).any(), p
    cells, consts = pack_observations(obs)
    assert cells.dtype == torch.uint8 and cells.shape[1] == CELL_PLANES and consts.dtype == torch.int16
    assert torch.equal(unpack_observations(cells, consts), obs)  # bit for bit
    assert cells[0].numel() + 2 * consts[0].numel() == 986  # bytes per observation (7,168 as float32)
    bad = obs[:2].clone()
    bad[1, P_BOMB_LIFE, 3, 3] = 0.55
    with pytest.raises(ValueError, match=re.escape("observation plane 6 (bomb_life) does not pack exactly")) as e:
        pack_observations(bad)
    assert "\n" not in str(e.value)
    bad = obs[:1].clone()
    bad[0, P_TIME, 2, 2] += 1 / 800  # a plane the packing keeps as one value per board must be one
    with pytest.raises(ValueError, match="plane 15 \\(time\\)"):
        pack_observations(bad)


def test_buffer_holds_exactly_the_demonstrators_pairs():
    env = make_env(num_envs=3, opponent="static", seed=1)
    demo = UCTDemonstrator(rollouts=6, seed=2)
    root, nxt = step_keys(False, True, soft_target=True)
    with torch.no_grad():
        window, _ = collect_window(env, demo, env.reset(), 4, root + [("next", k) for k in NEXT_KEYS])
    env.close()
    replay = DemoReplay(50, 8, soft=True)
    assert len(replay) == 0 and replay.sample() is None
    assert replay.write(window) == 12
    flat = window.reshape(-1)
    back = replay.buffer.storage[:12]
    assert torch.equal(unpack_observations(back["cells"], back["consts"]), flat["observation"])
    assert torch.equal(back["expert_action"], flat["expert_action"])
    assert torch.equal(back["expert_action"], flat["action"])  # the planner acted
    for key in ("mcts_visits", "mcts_values"):
        assert torch.equal(back[key], flat[key])
    assert replay.fill == pytest.approx(12 / 50)
    s = replay.sample()
    assert s.batch_size == (8,) and set(s.keys()) == {"observation", "expert_action", "mcts_visits", "mcts_values"}
    for i in range(8):  # every sampled pair is one of the window's pairs, observation and target together
        match = (flat["observation"] == s["observation"][i]).flatten(1).all(1)
        assert match.any() and (flat["expert_action"][match] == s["expert_action"][i]).all()


def test_a_learner_acting_demonstrator_writes_the_planners_labels_not_the_moves_played():
    """``demo.acting=learner``: the learner plays, the planner labels; the buffer's pairs are (the visited
    observation, the planner's label), never the move the learner played."""
    env = make_env(num_envs=3, opponent="static", seed=1)
    demo = UCTDemonstrator(rollouts=6, seed=2, actor=ConstantActor(0), acting="learner")
    root, _ = step_keys(False, True, extra=demo.window_keys())
    with torch.no_grad():
        window, _ = collect_window(env, demo, env.reset(), 4, root + [("next", k) for k in NEXT_KEYS])
    env.close()
    flat = window.reshape(-1)
    assert torch.all(flat["action"] == 0) and bool((flat["expert_action"] != 0).any())  # moves and labels differ
    replay = DemoReplay(50, 8)
    assert replay.write(window) == 12  # every step is a planner label (planner_step is all true)
    back = replay.buffer.storage[:12]
    assert torch.equal(unpack_observations(back["cells"], back["consts"]), flat["observation"])
    assert torch.equal(back["expert_action"], flat["expert_action"])


def test_ring_wraps_around_and_keeps_the_last_pairs():
    replay = DemoReplay(5, 64)
    replay.write(rows(3, 0))
    replay.write(rows(4, 3))  # pairs 0..6: slots 3, 4 then 0, 1 get pairs 3..6
    assert len(replay) == 5
    back = stored(replay)
    assert back["expert_action"].tolist() == [5, 0, 2, 3, 4]  # pairs 5, 6, 2, 3, 4 (action = pair % 6)
    assert torch.equal(back["observation"], rows(7)["observation"][[5, 6, 2, 3, 4]])
    replay.write(rows(12, 100))  # more than the buffer holds: its last 5 pairs
    assert sorted(stored(replay)["observation"][:, P_TIME, 0, 0].mul(800).round().long().tolist()) == list(
        range(107, 112)
    )
    draws = replay.sample()  # 64 draws with replacement from 5 pairs
    assert draws.batch_size == (64,)
    steps = set(draws["observation"][:, P_TIME, 0, 0].mul(800).round().long().tolist())
    assert steps <= set(range(107, 112)) and len(steps) >= 3


def test_only_planner_steps_are_written_when_the_window_marks_them():
    window = rows(6).reshape(2, 3)
    window["planner_step"] = torch.tensor([[True, False, True], [False, False, True]])
    replay = DemoReplay(10)
    assert replay.write(window) == 3
    assert stored(replay)["expert_action"].tolist() == [0, 2, 5]
    window["is_demo"] = torch.tensor([[False, True, False], [False, False, False]])
    assert replay.write(window, mask_key="is_demo") == 1  # the imitation loss's own mask key comes first
    assert stored(replay)["expert_action"].tolist() == [0, 2, 5, 1]


def _write_pairs(replay: DemoReplay, first: int, windows: int) -> None:
    for w in range(windows):
        replay.write(rows(7, first + 7 * w))


@pytest.mark.slow
def test_writers_in_several_processes_share_one_buffer():
    replay = DemoReplay(200, 16)
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_write_pairs, args=(replay, first, 10)) for first in (0, 400)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    assert len(replay) == 140
    back = stored(replay)
    step = back["observation"][:, P_TIME, 0, 0].mul(800).round().long()
    # every pair of both writers is there once (no slot written twice), observation and action together
    assert sorted(step.tolist()) == list(range(70)) + list(range(400, 470))
    assert torch.equal(back["expert_action"], step % 6)


def model_free_window(b: int = 2, t: int = 3) -> TensorDict:
    g = torch.Generator().manual_seed(0)
    return TensorDict(
        observation=torch.rand(b, t, 28, 8, 8, generator=g),
        action=torch.randint(0, 6, (b, t), generator=g),
        next=TensorDict(
            observation=torch.rand(b, t, 28, 8, 8, generator=g),
            reward=torch.randn(b, t, 1, generator=g),
            done=torch.zeros(b, t, 1, dtype=torch.bool),
            terminated=torch.zeros(b, t, 1, dtype=torch.bool),
            batch_size=[b, t],
        ),
        batch_size=[b, t],
    )


def test_model_free_update_adds_the_replay_term_only_with_a_filled_buffer():
    torch.manual_seed(0)
    model = make_actor_critic()
    losses = make_a3c_losses(model, compose_cfg("algo.demo_replay=10")["algo"])
    window = model_free_window()
    base, base_logs = a3c_loss(losses, window, is_demo=False)
    assert make_demo_replay(compose_cfg()) is None  # demo_replay 0: the worker adds nothing
    replay = make_demo_replay(compose_cfg("algo.demo_replay=10", "algo.demo_replay_coeff=0.5"))
    assert replay.size == 10 and replay.keys == ["expert_action"]
    assert replay.minibatch(0) == (None, 0.5)  # empty buffer: no term
    replay.write(rows(4))
    mb, w = replay.minibatch(0)
    assert w == 0.5 and mb.batch_size == (64,)
    total, logs = a3c_loss(losses, window, is_demo=False, replay=mb, replay_weight=w)
    with torch.no_grad():
        logp = torch.log_softmax(model.get_policy_operator()(mb.copy())["logits"], -1)
    ce = -logp.gather(-1, mb["expert_action"][:, None]).mean()
    assert total.item() == pytest.approx(base.item() + 0.5 * ce.item(), rel=1e-5)
    assert logs["replay_loss"] == pytest.approx(0.5 * ce.item(), rel=1e-5)
    agree = (logp.argmax(-1) == mb["expert_action"]).float().mean().item()
    assert logs["replay_agreement"] == pytest.approx(agree)
    assert {k: v for k, v in logs.items() if not k.startswith("replay")} == pytest.approx(base_logs)


def test_replay_under_the_safe_filter_keeps_the_safe_mask_and_scores_the_filtered_policy():
    """model.action_filter=safe: the filtered policy's distribution reads safe_mask, so the buffer keeps the mask
    each pair was decided under, and the replay term is the cross-entropy of the masked policy."""
    torch.manual_seed(0)
    cfg = compose_cfg("algo.demo_replay=10", "model.action_filter=safe")
    model = make_actor_critic(cfg["model"])
    losses = make_a3c_losses(model, cfg["algo"])
    replay = make_demo_replay(cfg)
    assert replay.keys == ["expert_action", "safe_mask"]
    pairs = rows(6)
    safe = torch.zeros(6, 6, dtype=torch.bool)
    safe[:, 0] = True  # Stop is always safe here; the planner's own action too (it acts inside the filter)
    safe[torch.arange(6), pairs["expert_action"]] = True
    pairs["safe_mask"] = safe
    replay.write(pairs)
    assert torch.equal(replay.buffer.storage[: len(replay)]["safe_mask"], safe)
    mb, w = replay.minibatch(0)
    window = model_free_window()
    window["safe_mask"] = torch.ones(*window.batch_size, 6, dtype=torch.bool)
    base, _ = a3c_loss(losses, window, is_demo=False)
    total, logs = a3c_loss(losses, window, is_demo=False, replay=mb, replay_weight=w)
    with torch.no_grad():
        logits = model.get_policy_operator()(mb.copy())["logits"]
    logp = torch.log_softmax(logits.masked_fill(~mb["safe_mask"], float("-inf")), -1)
    ce = -logp.gather(-1, mb["expert_action"][:, None]).mean()
    assert math.isfinite(ce.item()) and logs["replay_loss"] == pytest.approx(ce.item(), rel=1e-5)
    assert total.item() == pytest.approx(base.item() + ce.item(), rel=1e-5)


def test_replay_weight_anneals_linearly_on_global_frames():
    assert [replay_weight(2.0, 0, f) for f in (0, 10**9)] == [2.0, 2.0]
    assert [replay_weight(2.0, 1000, f) for f in (0, 250, 500, 1000, 5000)] == [2.0, 1.5, 1.0, 0.0, 0.0]
    replay = DemoReplay(4, 2, coeff=1.0, anneal_frames=100)
    replay.write(rows(2))
    assert replay.minibatch(40)[1] == pytest.approx(0.6) and replay.minibatch(40)[0] is not None
    assert replay.minibatch(100) == (None, 0.0)  # decayed: no minibatch drawn


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["algo.demo_replay=-1"], "algo.demo_replay must be an integer >= 0, got -1"),
        (["algo.demo_replay=1.5"], "algo.demo_replay must be an integer >= 0, got 1.5"),
        (["algo.demo_replay_batch=0"], "algo.demo_replay_batch must be an integer >= 1, got 0"),
        (["algo.demo_replay_coeff=-0.1"], "algo.demo_replay_coeff must be a finite number >= 0, got -0.1"),
        (["algo.demo_replay_anneal_frames=-5"], "algo.demo_replay_anneal_frames must be an integer >= 0, got -5"),
        (["k=0", "algo=a3c", "algo.demo_replay=100"], "algo.demo_replay=100 replays demonstrations but k=0"),
    ],
)
def test_bad_replay_values_raise_one_line(overrides, message):
    with pytest.raises(ValueError, match=re.escape(message)) as e:
        validate_train_config(compose_cfg(*overrides))
    assert "\n" not in str(e.value)


@pytest.mark.slow
def test_tiny_run_with_demo_replay_finishes_and_resumes(tmp_path):
    run = tmp_path / "run"
    args = [
        *TINY,
        "algo.demo_replay=300",
        "algo.demo_replay_batch=16",
        "algo.imitation_target=visits",
        "model.action_filter=safe",
    ]  # the recipe's filter: the replayed pairs carry their safe mask
    p = train_cli([*args, "total_frames=1200", f"hydra.run.dir={run}"], tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr
    m = read_metrics(run / "metrics.csv")
    # the model-free worker (another process) read what the demonstrator wrote: the buffer is shared
    assert np.nanmax(m["loss/replay_fill"]) > 0 and np.isfinite(m["loss/replay_loss"]).any()
    assert np.isfinite(m["demo/loss_replay_agreement"]).any()
    assert np.nanmax(m["demo/loss_imitation_target_entropy"]) > 0
    assert np.nanmax(m["demo/loss_replay_fill"]) <= 1.0
    # resume: the buffer is not in the checkpoint; it starts empty and refills
    p = train_cli([*args, "total_frames=2400", f"resume={run}"], tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr
    m = read_metrics(run / "metrics.csv")
    training = np.isnan(m["eval/greedy_reward_mean"])  # the last row is the end-of-run evaluation's
    assert m["frames"][-1] >= 2400 and not math.isnan(m["loss/replay_fill"][training][-1])
