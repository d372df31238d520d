"""The env's ``kill`` key: the opponent died and would have survived without the learner's bombs (the mirror of
``suicide``, one compiled rule for both: pomrl.envs.games.dies_without_bombs_of)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pomrl.envs import MiniPommermanEnv
from pomrl.envs.games import is_kill, is_suicide
from pomrl.sim.ascii import parse
from pomrl.sim.core import new_state, new_workspace

# the learner (agent 0) far away; the enemy (agent 1) at (3,3) next to a bomb at (3,4) about to explode
SCENE = """
. . . . . . . .
. . . . . . . .
. . . # # . . .
. . . 1 . . . .
. . . # . . . .
. . . . . . . .
. . . . . . . .
0 . . . . . . .
"""


def scene(*bombs: str) -> np.ndarray:
    return parse(SCENE.replace("0 . . . . . . .", "0 . . . . . . .\n" + "\n".join(bombs)))


def kill_and_suicide(s: np.ndarray, seat: int = 0) -> tuple[bool, bool]:
    """(is_kill by ``seat``, is_suicide of the enemy) for the step with both players standing still."""
    ws, cf = new_workspace(), new_state()
    return bool(is_kill(s, 0, 0, seat, cf, ws)), bool(is_suicide(s, 0, 0, 1 - seat, cf, ws))


@pytest.mark.parametrize(
    ("owners", "kill", "enemy_suicide"),
    [
        ((0,), True, False),  # the learner's bomb kills the enemy
        ((1,), False, True),  # the enemy's own bomb: its suicide, no kill
        ((0, 1), False, True),  # both: it would have died anyway (its own bomb), so not the learner's kill
    ],
)
def test_kill_rule(owners, kill, enemy_suicide):
    s = scene(*[f"bomb 3,{4 if o == 0 else 2} owner={o} life=1 blast=2" for o in owners])
    assert kill_and_suicide(s) == (kill, enemy_suicide)


@pytest.mark.parametrize("owner", [0, 1])
def test_env_writes_kill_on_the_last_step(owner):
    env = MiniPommermanEnv(num_envs=1, opponent="static", learner_seat=0, seed=0)
    td = env.reset()
    assert not td["kill"].any()
    env.games.states[0] = scene(f"bomb 3,4 owner={owner} life=1 blast=2")
    nxt = env.step(td.set("action", torch.zeros(1, dtype=torch.int64)))["next"]
    assert nxt["done"].item() and nxt["outcome"].item() == 1
    assert nxt["kill"].item() is (owner == 0)
    assert not nxt["suicide"].item()  # the learner did not die


def test_kill_only_on_episode_ends_and_never_in_a_loss():
    env = MiniPommermanEnv(num_envs=16, opponent="random", seed=4)
    td = env.reset()
    g = torch.Generator().manual_seed(1)
    for _ in range(200):
        td.set("action", torch.randint(0, 6, (16,), generator=g))
        data, td = env.step_and_maybe_reset(td)
        kill, out, done = data["next", "kill"][:, 0], data["next", "outcome"][:, 0], data["next", "done"][:, 0]
        assert not kill[~done].any() and not kill[out == -1].any()


def test_every_win_against_static_is_a_kill():
    """Static never bombs, so every enemy death is the agent's doing (pomrl.evaluate counts with the same rule)."""
    from pomrl.evaluate import BuiltinAgent, play_match, summarize

    res = play_match(BuiltinAgent("safe_random"), BuiltinAgent("static"), 30, 0, "random_corners", "paper")
    s = summarize(res)
    assert s["W"] > 10 and s["kills"] == s["W"] == s["W_by_kill"]
    assert (res["agent_kill"] == (res["outcome"] == 1)).all()
