"""The compiled game loop play_games."""

from __future__ import annotations

import numpy as np
import pytest

from pomrl.agents.match import play_games, summarize


def test_deterministic_and_seats_alternate():
    a = play_games("simple", "random", 30, seed=5)
    b = play_games(2, 1, 30, seed=5)
    for k in a:
        assert np.array_equal(a[k], b[k])
    assert list(a["seat"][:4]) == [0, 1, 0, 1]
    c = play_games("simple", "random", 30, seed=6)
    assert not np.array_equal(a["length"], c["length"])


def test_outcomes_and_rewards_agree():
    res = play_games("simple", "simple", 40, seed=1)
    o, r, to = res["outcome"], res["reward"], res["timeout"]
    assert ((res["length"] >= 1) & (res["length"] <= 800)).all()
    assert (r[o == 1] == 1).all() and (r[o == -1] == -1).all()
    assert (r[(o == 0) & to] == -1).all()  # a timeout is a -1 tie
    assert (to <= (res["length"] == 800)).all()
    assert (r[(o == 0) & ~to & (res["length"] < 800)] == 0).all()  # reference tie mode: double death gives 0
    paper = play_games("simple", "simple", 40, seed=1, tie_mode="paper")
    assert (paper["reward"][o == 0] == -1).all()
    s = summarize(res)
    assert s["win"] + s["loss"] + s["tie_double_death"] + s["tie_timeout"] == 40


def test_random_corner_starts_run():
    res = play_games("simple", "static", 10, seed=2, start_mode="random_corners")
    assert res["length"].min() >= 1


@pytest.mark.parametrize(
    "args, msg",
    [
        (("simpel", "random", 2, 0), "unknown agent"),
        (("simple", 9, 2, 0), "unknown agent kind"),
        (("simple", "random", -1, 0), "n must be"),
        (("simple", "random", 2, 0, "corners"), "unknown start mode"),
        (("simple", "random", 2, 0, "reference", "both"), "unknown tie mode"),
    ],
)
def test_bad_arguments(args, msg):
    with pytest.raises(ValueError, match=msg):
        play_games(*args)
