"""UCTDemonstrator: TensorDict keys, shapes and dtypes, the actor wrap, network-biased rollouts."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import ProbabilisticActor

from pomrl.mcts import UCTDemonstrator, UCTSearch
from pomrl.mcts.demonstrator import exact_trackers, make_network_rollout_policy
from pomrl.sim.constants import A_AMMO, A_BLAST, AGENT_FIELDS, OFF_AGENTS, STATE_SIZE
from pomrl.sim.core import new_state, step
from pomrl.sim.generate import reset
from pomrl.sim.rng import make_rng, make_rngs
from stub_actors import ConstantActor


def _states(n: int, seed: int = 0, steps: int = 6) -> np.ndarray:
    out = np.zeros((n, STATE_SIZE), dtype=np.int16)
    for b in range(n):
        s = new_state()
        reset(s, make_rng(seed + b), 1)
        for _ in range(steps):
            step(s, 0, 0)
        out[b] = s
    return out


def _td(n: int = 4) -> TensorDict:
    return TensorDict(
        {
            "state": torch.from_numpy(_states(n)),
            "seat": torch.arange(n, dtype=torch.int64) % 2,
            "observation": torch.zeros(n, 28, 8, 8),
        },
        batch_size=[n],
    )


def _logits_module() -> TensorDictModule:
    torch.manual_seed(0)
    net = nn.Sequential(nn.Flatten(), nn.Linear(28 * 64, 6))
    return TensorDictModule(net, in_keys=["observation"], out_keys=["logits"])


def test_keys_shapes_and_dtypes():
    demo = UCTDemonstrator(rollouts=40, seed=3)
    td = demo(_td(4))
    assert td["action"].shape == (4,) and td["action"].dtype == torch.int64
    assert torch.equal(td["action"], td["expert_action"])
    for key in ("mcts_visits", "mcts_values"):
        assert td[key].shape == (4, 6) and td[key].dtype == torch.float32
    assert torch.all(td["mcts_visits"].sum(-1) == 40)
    chosen = td["mcts_visits"].gather(-1, td["action"][:, None]).squeeze(-1)
    assert torch.all(chosen == td["mcts_visits"].max(-1).values)  # the robust child
    assert demo.in_keys == ["state", "seat"]
    assert demo.out_keys == ["action", "expert_action", "mcts_visits", "mcts_values", "planner_step", "mcts_rollouts"]
    assert td["planner_step"].dtype == torch.bool and td["planner_step"].all()  # trigger=always: every game
    assert td["mcts_rollouts"].dtype == torch.int64 and torch.all(td["mcts_rollouts"] == 40)


def test_same_as_the_searcher_and_reproducible():
    td = _td(3)
    a = UCTDemonstrator(rollouts=75, seed=9)(td.clone())
    b = UCTDemonstrator(rollouts=75, seed=9)(td.clone())
    assert torch.equal(a["mcts_visits"], b["mcts_visits"]) and torch.equal(a["action"], b["action"])
    acts, visits, values = UCTSearch(75, seed=9).search(td["state"].numpy(), td["seat"].numpy())
    assert np.array_equal(a["action"].numpy(), acts) and np.array_equal(a["mcts_values"].numpy(), values)


def test_unbatched_td():
    td = _td(1)[0]
    out = UCTDemonstrator(rollouts=20)(td)
    assert out["action"].shape == () and out["mcts_visits"].shape == (6,)


def test_missing_key_is_a_value_error():
    td = _td(2)
    del td["seat"]
    with pytest.raises(ValueError, match="seat"):
        UCTDemonstrator(rollouts=10)(td)


def test_wraps_an_actor():
    actor = ProbabilisticActor(
        _logits_module(),
        in_keys=["logits"],
        out_keys=["action"],
        distribution_class=torch.distributions.Categorical,
        return_log_prob=True,
    )
    demo = UCTDemonstrator(rollouts=30, actor=actor)
    assert "observation" in demo.in_keys and "logits" in demo.out_keys and "actor_action" in demo.out_keys
    td = demo(_td(4))
    assert td["logits"].shape == (4, 6) and "action_log_prob" in td.keys()
    assert td["actor_action"].shape == (4,)
    assert torch.equal(td["action"], td["expert_action"])
    assert torch.all(td["mcts_visits"].sum(-1) == 30)


def test_exact_trackers_read_the_enemy_from_the_state():
    st = _states(2)
    st[0, OFF_AGENTS + AGENT_FIELDS + A_AMMO] = 3
    st[1, OFF_AGENTS + A_BLAST] = 5
    tr = exact_trackers(st, np.array([0, 1]))
    from pomrl.features.planes import T_AMMO, T_BLAST

    assert tr[0, T_AMMO] == 3 and tr[1, T_BLAST] == 5


def test_network_biased_rollouts():
    policy = make_network_rollout_policy(_logits_module())
    st = _states(5)
    seats = np.array([0, 1, 0, 1, 0])
    p = policy(st, seats)
    assert p.shape == (5, 6) and np.allclose(p.sum(1), 1.0)
    # masked (pointless) actions get probability 0: in the start corner two moves hit the board edge
    from pomrl.features import action_mask_batch

    mask = np.zeros((5, 6), dtype=np.bool_)
    action_mask_batch(st, seats, mask)
    assert np.all(p[~mask] == 0.0) and np.all(p[mask] > 0.0)
    calls = []

    def counting(states, seats_):
        calls.append(states.shape[0])
        return policy(states, seats_)

    demo = UCTDemonstrator(rollouts=25, seed=1, rollout_policy=counting)
    td = demo(_td(3))
    assert torch.all(td["mcts_visits"].sum(-1) == 25)
    assert 0 < len(calls) <= 25 and max(calls) <= 3  # one batched call per iteration at most
    with pytest.raises(ValueError, match="temperature"):
        make_network_rollout_policy(_logits_module(), temperature=0)


def test_with_the_env():
    """The demonstrator as the policy of a MiniPommermanEnv rollout (skipped until the env room lands)."""
    envs = pytest.importorskip("pomrl.envs")
    env = envs.MiniPommermanEnv(num_envs=2, opponent="static", seed=0)
    demo = UCTDemonstrator(rollouts=20, seed=0)
    roll = env.rollout(5, demo, break_when_any_done=False)
    assert roll["expert_action"].shape == (2, 5) and roll["mcts_visits"].shape == (2, 5, 6)
    assert torch.all(roll["mcts_visits"].sum(-1) == 20)


def test_opponent_model_reaches_the_search():
    import pytest as _pytest

    from pomrl.mcts import UCTDemonstrator

    d = UCTDemonstrator(rollouts=10, opponent="static", seed=0)
    assert d.search.opponent == "static" and d.search.rollout_opponent == "static"
    with _pytest.raises(ValueError, match="opponent"):
        UCTDemonstrator(rollouts=10, opponent="nobody")


def _mixed_td():
    """Four games for seat 0: dangerous, quiet, dangerous, quiet (boards of test_danger.py)."""
    from test_danger import board

    states = np.stack([board(enemy=(3, 4)), board(), board(bombs=[(3, 6, 9, 3)]), board(flames=[(3, 5)])])
    td = TensorDict({"state": torch.from_numpy(states), "seat": torch.zeros(4, dtype=torch.int64)}, batch_size=[4])
    return td, np.array([True, False, True, False])


def test_trigger_danger_plans_only_on_dangerous_games():
    td, danger = _mixed_td()
    demo = UCTDemonstrator(rollouts=30, seed=7, actor=ConstantActor(4), trigger="danger")
    out = demo(td.clone())
    assert out["planner_step"].numpy().tolist() == danger.tolist()
    assert torch.all(out["action"][~out["planner_step"]] == 4)  # the actor's moves on quiet games
    assert torch.equal(out["expert_action"], out["action"]) and torch.all(out["actor_action"] == 4)
    idx = np.flatnonzero(danger)  # the planner's moves on dangerous games, each from its own stream
    a, visits, values = UCTSearch(30, seed=7).search(td["state"].numpy()[idx], np.zeros(2), rngs=make_rngs(7, 4)[idx])
    assert np.array_equal(out["action"].numpy()[idx], a) and np.array_equal(out["mcts_visits"].numpy()[idx], visits)
    assert out["mcts_rollouts"].tolist() == [30, 0, 30, 0] and torch.all(out["mcts_visits"][~danger] == 0)
    with pytest.raises(ValueError, match="actor"):
        UCTDemonstrator(rollouts=10, trigger="danger")
    with pytest.raises(ValueError, match="trigger"):
        UCTDemonstrator(rollouts=10, trigger="sometimes")


def test_acting_learner_plays_the_actor_and_keeps_the_planner_move_as_the_label():
    td, _ = _mixed_td()
    planner = UCTDemonstrator(rollouts=30, seed=7)(td.clone())
    out = UCTDemonstrator(rollouts=30, seed=7, actor=ConstantActor(4), acting="learner")(td.clone())
    assert torch.all(out["action"] == 4) and torch.all(out["actor_action"] == 4)  # the learner plays
    # the labels are the same searches as the planner-acting demonstrator's, on every game
    assert torch.equal(out["expert_action"], planner["expert_action"])
    assert torch.equal(out["mcts_visits"], planner["mcts_visits"]) and out["planner_step"].all()
    assert not torch.equal(out["expert_action"], out["action"])
    # with the danger trigger, quiet games carry no label (planner_step false) and the actor plays everywhere
    both = UCTDemonstrator(rollouts=30, seed=7, actor=ConstantActor(4), trigger="danger", acting="learner")
    out = both(td.clone())
    assert torch.all(out["action"] == 4) and out["planner_step"].tolist() == [True, False, True, False]
    with pytest.raises(ValueError, match="acting=learner needs an actor"):
        UCTDemonstrator(rollouts=10, acting="learner")
    with pytest.raises(ValueError, match="acting"):
        UCTDemonstrator(rollouts=10, actor=ConstantActor(4), acting="nobody")


def test_safe_random_planner_draws_uniformly_among_the_safe_actions():
    from test_danger import board

    from pomrl.agents.memory import MEMORY_SIZE
    from pomrl.agents.safe_random import safe_action_mask_batch

    unsafe = [board(flames=[(3, 4), (2, 3)]), board(bombs=[(3, 5, 2, 3)]), board(me=(0, 0), flames=[(0, 1)])]
    states = np.concatenate([np.stack(unsafe + [board()]), _states(16)])
    seats = torch.cat([torch.zeros(4, dtype=torch.int64), torch.arange(16) % 2])
    td = TensorDict({"state": torch.from_numpy(states), "seat": seats}, batch_size=[20])
    mask = np.zeros((20, 6), dtype=np.bool_)
    safe_action_mask_batch(td["state"].numpy(), td["seat"].numpy(), np.zeros(MEMORY_SIZE, dtype=np.int16), mask)
    assert not mask.all()  # the boards include unsafe actions, so the draw is constrained
    demo = UCTDemonstrator(rollouts=30, seed=3, planner="safe_random")
    counts = np.zeros((20, 6))
    for _ in range(300):
        out = demo(td.clone())
        a = out["action"].numpy()
        assert mask[np.arange(20), a].all() and torch.equal(out["expert_action"], out["action"])
        counts[np.arange(20), a] += 1
    # every safe action is drawn, about uniformly; the visits are that uniform distribution; no search was run
    assert np.array_equal(counts > 0, mask)
    share = counts / counts.sum(axis=1, keepdims=True)
    uniform = mask / mask.sum(axis=1, keepdims=True)
    assert np.abs(share - uniform).max() < 0.12
    assert np.allclose(out["mcts_visits"].numpy(), uniform) and torch.all(out["mcts_values"] == 0)
    assert torch.all(out["mcts_rollouts"] == 0) and out["planner_step"].all()
    # one seed, one stream of draws; the learner acts and the draw is only the label under acting=learner
    first = UCTDemonstrator(rollouts=30, seed=3, planner="safe_random")(td.clone())["action"]
    again = UCTDemonstrator(rollouts=30, seed=3, planner="safe_random")(td.clone())["action"]
    other = UCTDemonstrator(rollouts=30, seed=4, planner="safe_random")(td.clone())["action"]
    assert torch.equal(first, again) and not torch.equal(first, other)
    dagger = UCTDemonstrator(rollouts=30, seed=3, actor=ConstantActor(4), acting="learner", planner="safe_random")
    out = dagger(td.clone())
    assert torch.all(out["action"] == 4) and torch.equal(out["expert_action"], first)
    with pytest.raises(ValueError, match="planner"):
        UCTDemonstrator(rollouts=10, planner="oracle")


def test_adaptive_budget_gives_dangerous_games_more_rollouts():
    td, danger = _mixed_td()
    demo = UCTDemonstrator(rollouts=20, seed=1, budget="adaptive", adaptive_ratio=3.0)
    out = demo(td.clone())
    r = out["mcts_rollouts"].numpy()
    assert np.all(r[danger] == r[0]) and np.all(r[~danger] == r[1]) and r[0] == 3 * r[1]  # share 0.5: 30 / 10
    assert out["mcts_visits"].sum(-1).tolist() == r.tolist() and out["planner_step"].all()
    assert demo.controller.moves == 4 and demo.controller.spent == r.sum()


def test_window_logs_and_the_learned_opponent_model():
    envs = pytest.importorskip("pomrl.envs")
    env = envs.MiniPommermanEnv(num_envs=2, opponent="simple", seed=0, opponent_action=True)
    demo = UCTDemonstrator(rollouts=10, seed=0, opponent="learned")
    assert demo.window_keys() == (["planner_step", "mcts_rollouts", "state", "seat"], ["opponent_action"])
    assert demo.search.opponent_weights is demo.learner.weights  # the search reads the learner's array
    roll = env.rollout(6, demo, break_when_any_done=False)
    before = demo.learner.weights.copy()
    logs = demo.window_logs(roll)
    assert logs["planner_share"] == 1.0 and logs["rollouts_mean"] == logs["rollouts_p90"] == 10.0
    assert 0.0 <= logs["opp_model_acc"] <= 1.0
    assert not np.array_equal(before, demo.learner.weights)
    plain = UCTDemonstrator(rollouts=10)
    assert plain.window_keys() == (["planner_step", "mcts_rollouts"], []) and plain.learner is None


def test_network_rollout_policy_of_a_filtered_model():
    from pomrl.agents import MEMORY_SIZE
    from pomrl.agents.safe_random import safe_action_mask_batch
    from pomrl.features import action_mask_batch
    from pomrl.models import make_actor_critic

    model = make_actor_critic({"action_filter": "safe", "compute_dtype": "float32"})
    policy = make_network_rollout_policy(model.get_policy_operator())
    from test_danger import board

    st = np.stack([board(flames=[(3, 4)]), board(bombs=[(3, 4, 1, 2)]), board(), board(enemy=(3, 4))])
    seats = np.array([0, 0, 0, 1])
    p = policy(st, seats)
    safe, mask = np.zeros((4, 6), dtype=np.bool_), np.zeros((4, 6), dtype=np.bool_)
    safe_action_mask_batch(st, seats, np.zeros(MEMORY_SIZE, dtype=np.int16), safe)
    action_mask_batch(st, seats, mask)
    assert np.allclose(p.sum(1), 1.0) and np.all(p[~(safe & mask)] == 0.0) and (~safe).any()
