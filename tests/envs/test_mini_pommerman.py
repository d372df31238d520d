"""MiniPommermanEnv: specs, rollouts against every opponent, seeding, partial resets, the state round trip,
episode statistics, rendering and the factory."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torchrl.envs import check_env_specs

from pomrl.envs import MiniPommermanEnv, make_env
from pomrl.sim import state_from_json, step
from pomrl.sim.constants import A_ALIVE, AGENT_FIELDS, OFF_AGENTS, OFF_STEP, STATE_SIZE

OPPONENTS = ["static", "random", "simple", "safe_random"]


def random_actions(seed, T, B):
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 6, (T, B), generator=g)


def play(env, actions):
    """Step ``env`` with ``actions`` [T, B] through step_and_maybe_reset; the stacked transitions [T, B]."""
    td = env.reset()
    out = []
    for t in range(actions.shape[0]):
        td.set("action", actions[t])
        data, td = env.step_and_maybe_reset(td)
        out.append(data.clone())
    return torch.stack(out, 0)


@pytest.mark.parametrize("opponent", OPPONENTS)
def test_check_env_specs(opponent):
    check_env_specs(MiniPommermanEnv(num_envs=3, opponent=opponent, seed=1))


def test_check_env_specs_single_game_fixed_seat():
    check_env_specs(MiniPommermanEnv(num_envs=1, learner_seat=1, start_mode="reference", tie_mode="reference"))


@pytest.mark.parametrize("k", [1, 10, 15])
def test_check_env_specs_with_danger_planes(k):
    env = MiniPommermanEnv(num_envs=3, opponent="random", seed=1, danger_planes=k)
    assert env.observation_spec["observation"].shape == (3, 28 + k, 8, 8)
    check_env_specs(env)


def test_danger_planes_follow_the_28_planes_and_default_zero_is_unchanged():
    """The planes after the 28 are pomrl.features.danger's of the same state; the first 28 (and every other key)
    are those of the env without danger planes, step for step (same seed, same actions)."""
    from pomrl.features.danger import danger_planes

    actions = random_actions(4, 60, 4)
    plain = play(MiniPommermanEnv(num_envs=4, opponent="simple", seed=2), actions)
    rich = play(MiniPommermanEnv(num_envs=4, opponent="simple", seed=2, danger_planes=10), actions)
    assert plain["observation"].shape[-3] == 28 and rich["observation"].shape[-3] == 38
    for key in ("observation", ("next", "observation")):
        torch.testing.assert_close(rich[key][..., :28, :, :], plain[key], rtol=0, atol=0)
        state = (rich["state"] if key == "observation" else rich["next", "state"]).reshape(-1, STATE_SIZE)
        extra = torch.from_numpy(danger_planes(state.numpy(), 10)).reshape(*rich.shape, 10, 8, 8)
        torch.testing.assert_close(rich[key][..., 28:, :, :], extra, rtol=0, atol=0)
    assert rich["observation"][..., 28:, :, :].any()  # bombs were laid: some cell was deadly
    for key in plain.keys(True, True):
        if "observation" not in key:
            assert torch.equal(rich[key], plain[key]), key
    with pytest.raises(ValueError, match="danger_planes"):
        MiniPommermanEnv(danger_planes=16)
    assert make_env({"danger_planes": 2}).reset()["observation"].shape == (1, 30, 8, 8)


@pytest.mark.parametrize("B", [1, 16])
@pytest.mark.parametrize("opponent", OPPONENTS)
def test_random_rollouts(opponent, B):
    env = MiniPommermanEnv(num_envs=B, opponent=opponent, seed=7)
    T = 150
    data = play(env, random_actions(0, T, B))
    nxt = data["next"]
    assert data.batch_size == torch.Size([T, B])
    obs = nxt["observation"]
    assert obs.dtype == torch.float32 and obs.shape == (T, B, 28, 8, 8)
    assert obs.min() >= 0 and obs.max() <= 1
    done = nxt["done"][..., 0]
    assert torch.equal(nxt["terminated"], nxt["done"]) and not nxt["truncated"].any()
    assert done.sum() > 0  # random learners finish episodes within 150 steps
    # statistics only on episode ends; outcome agrees with the final reward (paper tie mode: ties give -1)
    for k in ("episode_reward", "outcome", "suicide"):
        assert not nxt[k][~done].any()
    r = nxt["reward"][..., 0]
    assert not r[~done].any()
    out = nxt["outcome"][..., 0]
    assert torch.all(out[done & (r == 1)] == 1)
    assert torch.all(out[done & (r == -1)] != 1)
    assert torch.equal(nxt["episode_reward"][..., 0][done], r[done])
    assert not nxt["suicide"][..., 0][out == 1].any()  # a winner did not die
    # the seat is fixed within an episode and drawn per episode
    seats = data["seat"]
    assert set(seats.unique().tolist()) <= {0, 1}
    if B == 16:
        assert set(seats.unique().tolist()) == {0, 1}


@pytest.mark.parametrize("opponent", OPPONENTS)
def test_state_round_trip(opponent):
    """Stepping the sim from the TD's state with the learner's action (and the opponent's) gives the next state."""
    env = MiniPommermanEnv(num_envs=8, opponent=opponent, seed=3)
    data = play(env, random_actions(1, 60, 8))
    for t in range(60):
        for b in range(8):
            s = data["state"][t, b].numpy()
            a = int(data["action"][t, b])
            seat = int(data["seat"][t, b])
            want = data["next", "state"][t, b].numpy()
            candidates = [0] if opponent == "static" else range(6)
            ok = False
            for o in candidates:
                x = s.copy()
                step(x, a if seat == 0 else o, o if seat == 0 else a)
                ok = ok or np.array_equal(x, want)
            assert ok, (t, b)


def test_same_seed_same_rollouts_different_seed_differs():
    acts = random_actions(5, 80, 4)
    a = play(MiniPommermanEnv(num_envs=4, opponent="simple", seed=11), acts)
    b = play(MiniPommermanEnv(num_envs=4, opponent="simple", seed=11), acts)
    c = play(MiniPommermanEnv(num_envs=4, opponent="simple", seed=12), acts)
    assert (a == b).all()
    assert not torch.equal(a["state"], c["state"])


def test_set_seed_restarts_the_streams():
    env = MiniPommermanEnv(num_envs=4, opponent="random", seed=0)
    acts = random_actions(2, 40, 4)
    env.set_seed(21)
    a = play(env, acts)
    env.set_seed(21)
    b = play(env, acts)
    assert (a == b).all()
    fresh = play(MiniPommermanEnv(num_envs=4, opponent="random", seed=21), acts)
    assert (a == fresh).all()


def test_partial_reset_leaves_other_games_untouched():
    env = MiniPommermanEnv(num_envs=5, opponent="random", seed=4)
    td = env.reset()
    for _ in range(6):
        td.set("action", torch.zeros(5, dtype=torch.int64))
        td = env.step(td)["next"]
    before = td.clone()
    internal = env.games.states.copy()
    mask = torch.zeros(5, 1, dtype=torch.bool)
    mask[2] = True
    td.set("_reset", mask)
    after = env.reset(td)
    keep = torch.tensor([0, 1, 3, 4])
    for k in ("observation", "state", "seat", "action_mask"):
        assert torch.equal(after[k][keep], before[k][keep])
    np.testing.assert_array_equal(env.games.states[keep.numpy()], internal[keep.numpy()])
    assert after["state"][2, OFF_STEP] == 0 and before["state"][2, OFF_STEP] == 6
    assert not after["done"].any()


def _scene(enemy_bomb: bool):
    """Agent 0 at (3,3) next to a bomb at (3,4) about to explode, owned by agent 1 or by agent 0."""
    rows = [[0] * 8 for _ in range(8)]
    rows[3][3] = 10
    rows[7][7] = 11
    rows[3][4] = 3
    owner = 1 if enemy_bomb else 0
    return state_from_json(
        {
            "step_count": 30,
            "board": rows,
            "agents": [
                {
                    "agent_id": 0,
                    "is_alive": True,
                    "position": [3, 3],
                    "ammo": 0,
                    "blast_strength": 2,
                    "can_kick": False,
                },
                {
                    "agent_id": 1,
                    "is_alive": True,
                    "position": [7, 7],
                    "ammo": 0,
                    "blast_strength": 2,
                    "can_kick": False,
                },
            ],
            "bombs": [
                {"position": [3, 4], "bomber_id": owner, "life": 1, "blast_strength": 3, "moving_direction": None}
            ],
            "flames": [],
            "items": [],
        }
    )


@pytest.mark.parametrize("enemy_bomb", [False, True])
def test_suicide_is_death_by_own_bomb(enemy_bomb):
    env = MiniPommermanEnv(num_envs=1, opponent="static", learner_seat=0, seed=0)
    td = env.reset()
    env.games.states[0] = _scene(enemy_bomb)  # the env is stateful: play on from the hand-made position
    td = env.step(td.set("action", torch.zeros(1, dtype=torch.int64)))["next"]
    assert td["done"].item() and td["outcome"].item() == -1 and td["reward"].item() == -1
    assert td["suicide"].item() is (not enemy_bomb)
    assert td["episode_reward"].item() == -1


def test_every_death_against_static_is_a_suicide():
    env = MiniPommermanEnv(num_envs=16, opponent="static", seed=9)
    nxt = play(env, random_actions(3, 200, 16))["next"]
    died = nxt["done"][..., 0] & (nxt["outcome"][..., 0] == -1)
    assert died.sum() > 5
    assert nxt["suicide"][..., 0][died].all()


def test_fixed_seats_and_reference_start():
    for seat in (0, 1):
        env = MiniPommermanEnv(num_envs=4, learner_seat=seat, start_mode="reference", seed=2)
        td = env.reset()
        assert (td["seat"] == seat).all()
        s = td["state"].numpy()
        me = OFF_AGENTS + seat * AGENT_FIELDS
        want = (1, 1) if seat == 0 else (6, 6)
        assert (s[:, me + 1] == want[0]).all() and (s[:, me + 2] == want[1]).all()
        assert (s[:, me + A_ALIVE] == 1).all()
        # the self-position plane is the learner's own cell
        assert (td["observation"][:, 13, want[0], want[1]] == 1).all()


def test_finished_game_is_frozen_until_reset():
    env = MiniPommermanEnv(num_envs=1, opponent="static", learner_seat=0, seed=0)
    td = env.reset()
    env.games.states[0] = _scene(False)
    td.set("action", torch.zeros(1, dtype=torch.int64))
    nxt = env.step(td)["next"]
    assert nxt["done"].item()
    again = env.step(nxt.set("action", torch.zeros(1, dtype=torch.int64)))["next"]
    assert again["done"].item() and again["reward"].item() == 0 and again["outcome"].item() == 0
    assert torch.equal(again["state"], nxt["state"])


def test_bad_arguments_raise_value_error():
    with pytest.raises(ValueError, match="opponent|agent"):
        MiniPommermanEnv(opponent="nobody")
    with pytest.raises(ValueError, match="num_envs"):
        MiniPommermanEnv(num_envs=0)
    with pytest.raises(ValueError, match="start mode"):
        MiniPommermanEnv(start_mode="middle")
    with pytest.raises(ValueError, match="tie mode"):
        MiniPommermanEnv(tie_mode="draw")
    with pytest.raises(ValueError, match="learner_seat"):
        MiniPommermanEnv(learner_seat=2)
    env = MiniPommermanEnv(num_envs=2)
    td = env.reset()
    td.set("action", torch.tensor([0, 9]))
    with pytest.raises(ValueError, match="action"):
        env.step(td)
    with pytest.raises(ValueError, match="render mode"):
        env.render(mode="human")


def test_render():
    env = MiniPommermanEnv(num_envs=2, seed=1)
    env.reset()
    text = env.render(mode="ansi", index=1)
    assert len(text.splitlines()[0].split()) == 8 and "learner plays agent" in text
    img = env.render(mode="rgb_array")
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.shape[0] >= img.shape[1] >= 64
    assert len(np.unique(img.reshape(-1, 3), axis=0)) >= 4


def test_make_env_from_dict_and_hydra_config():
    env = make_env({"num_envs": 3, "opponent": "random", "seed": 5})
    assert env.batch_size == torch.Size([3]) and env.opponent == "random"
    from omegaconf import OmegaConf

    from pomrl.config import CONF_DIR

    cfg = OmegaConf.load(CONF_DIR / "env" / "mini_pommerman.yaml")
    env = make_env(cfg, opponent={"name": "simple"}, num_envs=2)
    assert env.batch_size == torch.Size([2]) and env.opponent == "simple"
    assert env.reset()["state"].shape == (2, STATE_SIZE)
    with pytest.raises(ValueError, match="unknown env option"):
        make_env({"num_env": 3})
    with pytest.raises(ValueError, match="max_steps"):
        make_env({"max_steps": 100})


def test_docstring_examples_run():
    import doctest

    import pomrl.envs.mini_pommerman as mod

    res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert res.attempted > 5 and res.failed == 0


def test_enemy_planes_follow_the_tracker():
    """The enemy's ammo / blast / kick planes are tracked from sight; from a game start they equal the truth."""
    env = MiniPommermanEnv(num_envs=16, opponent="simple", seed=8)
    nxt = play(env, random_actions(4, 200, 16))["next"]
    s = nxt["state"].numpy()
    seat = nxt["seat"].numpy()
    eo = OFF_AGENTS + (1 - seat) * AGENT_FIELDS
    truth = np.stack([np.take_along_axis(s, (eo + k)[..., None], -1)[..., 0] for k in (3, 4, 5)], -1)
    planes = nxt["observation"][:, :, 19:22, 0, 0].numpy()
    np.testing.assert_allclose(planes, truth / np.array([10.0, 10.0, 1.0]), atol=1e-6)
    assert (truth[..., 1] > 2).any()  # some SimpleAgent picked up IncrRange


def test_skipped_step_proc_data_is_torchrls_no_op():
    """The env skips torchrl's post-processing of a step's output: on this env's step outputs (batch sizes 1 and
    5, games that end and restart) torchrl's own EnvBase._step_proc_data returns the same entries, unchanged;
    with run_type_checks the env runs torchrl's."""
    from torchrl.envs import EnvBase

    from pomrl.envs.games import step_games

    for B in (1, 5):
        env = MiniPommermanEnv(num_envs=B, opponent="random", seed=3, safe_mask=True)
        td = env.reset()
        for _ in range(40):
            td.set("action", torch.randint(0, 6, (B,)))
            out = env._to_td(step_games(env.games, env._actions(td)), with_reward=True)
            assert env._step_proc_data(out) is out
            ref = EnvBase._step_proc_data(env, out.clone())
            assert set(ref.keys(True, True)) == set(out.keys(True, True))
            for key in out.keys(True, True):
                assert ref.get(key).shape == out.get(key).shape and torch.equal(ref.get(key), out.get(key)), key
            _, td = env.step_and_maybe_reset(td)
    env.run_type_checks = True
    bad = out.clone().set("reward", out["reward"].double())
    with pytest.raises(TypeError, match="reward.dtype"):
        env._step_proc_data(bad)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"opponent": "random"},
        {"opponent": "simple", "safe_mask": True, "opponent_action": True, "danger_planes": 3},
    ],
)
def test_step_and_maybe_reset_fast_path_matches_torchrl(kwargs):
    """The env's own step_and_maybe_reset (the compiled step resets the games it ends) gives, entry for entry, the
    tensordicts of torchrl's generic EnvBase._step_and_maybe_reset (step, step_mdp, reset with "_reset", where
    merge), over a few hundred steps with partial resets; the root's entries that the reset does not write (the
    action, a policy's outputs, nested or not) are zeroed on the rows reset in both."""
    from torchrl.envs import EnvBase

    fast, generic = (MiniPommermanEnv(num_envs=8, seed=5, **kwargs) for _ in range(2))
    td_f, td_g = fast.reset(), generic.reset()
    g = torch.Generator().manual_seed(0)
    ended = 0
    for _ in range(300):
        action, logits = torch.randint(0, 6, (8,), generator=g), torch.randn(8, 6, generator=g)
        for td in (td_f, td_g):
            td.set("action", action.clone())
            td.set("logits", logits.clone())
            td.set(("policy", "hidden"), logits[:, :2].clone())
        out_f, td_f = fast.step_and_maybe_reset(td_f)
        out_g, td_g = EnvBase._step_and_maybe_reset(generic, td_g)
        for a, b in ((out_f, out_g), (td_f, td_g)):
            assert set(a.keys(True, True)) == set(b.keys(True, True))
            for key in b.keys(True, True):
                assert a.get(key).dtype == b.get(key).dtype and torch.equal(a.get(key), b.get(key)), key
        ended += int(out_f["next", "done"].sum())
    assert ended > 20
    np.testing.assert_array_equal(fast.games.states, generic.games.states)
