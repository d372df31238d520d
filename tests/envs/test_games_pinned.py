"""Pinned results of the batched games (:mod:`pomrl.envs.games`): a fixed-seed sequence of resets and
random-action steps, every output array hashed.

The expected digests were recorded once from the code before issue 14's refactor (the compiled reset / step took
some 20 arrays by position; every call now names them by keyword). A refactor must leave them as they are; only a
deliberate change of the games' behaviour may re-record them (and says so in its commit).
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from pomrl.envs.games import make_games, reset_games, step_games

_FIELDS = (
    "obs",
    "state",
    "seat",
    "mask",
    "reward",
    "done",
    "ep_reward",
    "outcome",
    "suicide",
    "kill",
    "safe_mask",
    "opp_action",
)

CASES = {
    "static": {"opponent": "static"},
    "random": {"opponent": "random"},
    "simple": {"opponent": "simple"},
    "safe_random": {"opponent": "safe_random"},
    "simple_reference_seat1": {
        "opponent": "simple",
        "start_mode": "reference",
        "tie_mode": "reference",
        "learner_seat": 1,
    },
}


def run_case(name: str, steps: int = 80, num_envs: int = 4) -> dict:
    """Reset, then ``steps`` steps with random learner actions, resetting the finished games after each step;
    returns the sha256 of every output of every call and a few totals."""
    g = make_games(num_envs, seed=21, safe_mask=True, opponent_action=True, **CASES[name])
    draws = np.random.default_rng(5)
    h = hashlib.sha256()
    rewards = 0.0
    dones = kills = suicides = 0
    out = reset_games(g)
    for t in range(steps):
        for f in _FIELDS:
            h.update(np.ascontiguousarray(getattr(out, f)).tobytes())
        out = step_games(g, draws.integers(0, 6, num_envs).astype(np.int64))
        rewards += float(out.reward.sum())
        dones += int(out.done.sum())
        kills += int(out.kill.sum())
        suicides += int(out.suicide.sum())
        for f in _FIELDS:
            h.update(np.ascontiguousarray(getattr(out, f)).tobytes())
        if out.done.any():
            out = reset_games(g, out.done[:, 0].copy())
        elif t % 17 == 16:
            out = reset_games(g, np.arange(num_envs) == t % num_envs)  # a partial reset of a running game
    return {"sha256": h.hexdigest()[:24], "reward": rewards, "done": dones, "kill": kills, "suicide": suicides}


# recorded from the code before the refactor (see the module docstring)
EXPECTED: dict[str, dict] = {
    "random": {"sha256": "0b94c361434ebf337e821f67", "reward": -1.0, "done": 13, "kill": 0, "suicide": 7},
    "safe_random": {"sha256": "6350fc6895c636a8b9bfb546", "reward": -5.0, "done": 5, "kill": 0, "suicide": 5},
    "simple": {"sha256": "5d3c34b52cfd92f9a44a5454", "reward": -6.0, "done": 6, "kill": 0, "suicide": 5},
    "simple_reference_seat1": {
        "sha256": "500e10249254992c4a29d493",
        "reward": -15.0,
        "done": 15,
        "kill": 0,
        "suicide": 15,
    },
    "static": {"sha256": "081f28c996e022255922b5ea", "reward": -5.0, "done": 5, "kill": 0, "suicide": 5},
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_games_are_pinned(name):
    assert run_case(name) == EXPECTED[name]


@pytest.mark.parametrize("opp", ["simple", "random"])
def test_step_restart_games_is_a_step_then_a_masked_reset_merged_in(opp):
    """pomrl.envs.games.step_restart_games (one compiled step-and-reset, as DaggerGames.collect plays) gives the
    outputs of step_games followed by reset_games(mask=done) with the fresh games' RESTART_KEYS written over the
    ended ones, and leaves the games in the same state, over many steps with games ending on the way."""
    from pomrl.envs.games import RESTART_KEYS, step_restart_games

    n = 16
    a = make_games(n, opp, "random_corners", "paper", seed=5, safe_mask=True)
    b = make_games(n, opp, "random_corners", "paper", seed=5, safe_mask=True)
    reset_games(a), reset_games(b)
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(120):
        actions = rng.integers(0, 6, n)
        got = step_restart_games(a, actions.copy())
        want = step_games(b, actions.copy())
        done = want.done[:, 0]
        if done.any():
            fresh = reset_games(b, mask=done)
            for key in RESTART_KEYS:
                getattr(want, key)[done] = getattr(fresh, key)[done]
            ended += int(done.sum())
        for key in (*RESTART_KEYS, "reward", "done", "ep_reward", "outcome", "suicide", "kill"):
            np.testing.assert_array_equal(getattr(got, key), getattr(want, key), err_msg=key)
        np.testing.assert_array_equal(a.states, b.states)
    assert ended > n  # games ended and restarted, several times per slot on average
