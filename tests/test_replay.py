"""pomrl.replay: records in the reference trace format (checked by pomrl.sim.conformance), save/load round
trips, and validation of malformed files (ValueError naming the field; fuzzed with hypothesis)."""

from __future__ import annotations

import copy
import gzip
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pomrl.evaluate import BuiltinAgent
from pomrl.play import play_game
from pomrl.replay import load_replay, record_episode, save_replays, validate_episode
from pomrl.sim import conformance
from pomrl.sim.constants import OFF_STEP
from pomrl.sim.core import num_alive
from pomrl.sim.rng import make_rngs


def _game(a: str, b: str, seed: int, max_steps: int = 800, start_mode: str = "random_corners"):
    r = make_rngs(seed, 3)
    return play_game(BuiltinAgent(a), BuiltinAgent(b), 0, (r[0], r[1], r[2]), start_mode, max_steps)


@pytest.fixture(scope="module")
def short_record() -> dict:
    init, actions, states = _game("simple", "random", 4, max_steps=8)
    return record_episode(init, actions, states, ["simple", "random"], "random_corners", "paper", {"seat": 0})


def test_record_is_a_reference_trace_and_round_trips(tmp_path):
    init, actions, states = _game("simple", "simple", 11)
    rec = record_episode(init, actions, states, ["simple", "simple"], "random_corners", "paper", {"seat": 0})
    assert rec["length"] == len(actions) and rec["steps"][-1]["done"] and rec["result"] in ("Win", "Tie")
    assert rec["final_reward"] == rec["steps"][-1]["r"]
    assert rec["pomrl"]["start_mode"] == "random_corners" and rec["pomrl"]["tie_mode"] == "paper"
    assert conformance.replay_episode(rec) == (len(actions), len(actions), None)
    for name in ("g.jsonl", "g.jsonl.gz"):
        path = save_replays(tmp_path / name, [rec, rec])
        assert conformance.main([str(path)]) == 0
        eps = load_replay(path)
        assert len(eps) == 2
        np.testing.assert_array_equal(eps[0]["states"], np.stack([init, *states]))
        np.testing.assert_array_equal(eps[1]["actions"], np.asarray(actions))
        assert eps[0]["record"] == json.loads(json.dumps(rec))


def test_double_death_keeps_reference_rewards_and_records_the_paper_ones():
    """A double death before step 800: r = [0, 0] (reference rule, so conformance passes), paper -1, -1."""
    for seed in range(400):
        init, actions, states = _game("random", "random", seed)
        if not (states[-1][OFF_STEP] < 800 and num_alive(states[-1]) == 0):
            continue
        rec = record_episode(init, actions, states, ["random", "random"], "random_corners", "paper")
        assert rec["result"] == "Tie" and rec["winners"] == [] and rec["final_reward"] == [0, 0]
        assert rec["pomrl"]["paper_final_reward"] == [-1, -1]
        assert conformance.replay_episode(rec)[2] is None
        return
    pytest.fail("no double death in 400 random games")


def test_truncated_game_is_incomplete_and_valid(short_record, tmp_path):
    assert short_record["length"] == 8 and short_record["result"] == "Incomplete"
    assert not short_record["steps"][-1]["done"] and short_record["winners"] == []
    path = save_replays(tmp_path / "t.jsonl", [short_record])
    assert load_replay(path)[0]["states"].shape[0] == 9
    assert conformance.main([str(path)]) == 0


def test_bundled_scenarios_load(data_dir):
    eps = load_replay(data_dir / "scenarios.jsonl.gz")
    assert len(eps) == 43 and sum(len(e["actions"]) for e in eps) == 119


def _write(tmp_path, ep) -> str:
    path = tmp_path / "r.jsonl"
    path.write_text(json.dumps(ep) + "\n")
    return str(path)


def _set(rec: dict, path: tuple, value) -> dict:
    rec = copy.deepcopy(rec)
    node = rec
    for k in path[:-1]:
        node = node[k]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return rec


_DELETE = object()


@pytest.mark.parametrize(
    ("path", "value", "needle"),
    [
        (("steps", 3, "a"), [0, 9], r"steps\[3\]\.a\[1\]"),
        (("steps", 3, "a"), "up", r"steps\[3\]\.a: expected a list"),
        (("steps", 3, "a"), _DELETE, r"steps\[3\]\.a: missing field"),
        (("steps", 2, "s", "board", 0, 0), 99, r"steps\[2\]\.s\.board\[0\]\[0\]: unknown cell code 99"),
        (("steps", 2, "s", "agents"), [], r"steps\[2\]\.s\.agents"),
        (("steps", 1, "r"), [1, -1], r"steps\[1\]\.r"),
        (("steps", 1, "done"), "no", r"steps\[1\]\.done"),
        (("steps", 0, "result"), "Lost", r"steps\[0\]\.result"),
        (("steps", 5, "s", "step_count"), 77, r"steps\[5\]\.s: not the simulator's next state.*step_count"),
        (("init", "agents", 0, "ammo"), -1, r"init\.agents\[0\]\.ammo"),
        (("init",), _DELETE, r"init: missing field"),
        (("steps",), {}, r"steps: expected a list"),
        (("length",), 3, r"length: 3 but there are 8 steps"),
        (("final_reward",), [1], r"final_reward"),
        (("agents",), ["simple"], r"agents"),
        (("pomrl", "tie_mode"), "silly", r"pomrl\.tie_mode"),
    ],
)
def test_malformed_field_is_named(short_record, tmp_path, path, value, needle):
    with pytest.raises(ValueError, match=r"episode 0 \(line 1\): " + needle):
        load_replay(_write(tmp_path, _set(short_record, path, value)))


def test_malformed_files(short_record, tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        load_replay(tmp_path / "missing.jsonl")
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps(short_record) + "\n{not json\n")
    with pytest.raises(ValueError, match=r"episode 1 \(line 2\): not valid JSON"):
        load_replay(bad)
    bad.write_text(json.dumps(short_record).replace("[0, 0]", "[NaN, 0]", 1) + "\n")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_replay(bad)
    bad.write_text("\n\n")
    with pytest.raises(ValueError, match="no episodes"):
        load_replay(bad)
    gz = tmp_path / "cut.jsonl.gz"
    gz.write_bytes(gzip.compress((json.dumps(short_record) + "\n").encode())[:200])
    with pytest.raises(ValueError, match="unreadable"):
        load_replay(gz)
    over = _set(short_record, ("steps", 7, "done"), True)
    over = _set(over, ("steps", 7, "result"), "Tie")
    with pytest.raises(ValueError, match=r"steps\[7\]\.(r|result)"):
        validate_episode(over)


def test_step_after_the_end_is_rejected(tmp_path):
    init, actions, states = _game("simple", "static", 2)
    rec = record_episode(init, actions, states, ["simple", "static"])
    assert rec["steps"][-1]["done"]
    rec["steps"].append(copy.deepcopy(rec["steps"][-1]))
    with pytest.raises(ValueError, match=rf"steps\[{len(actions)}\]: the game was already over"):
        validate_episode(rec)


# ------------------------------------------------------------------------------------------------ fuzzing

_JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**40), 2**40) | st.floats(allow_nan=False) | st.text(max_size=4),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=8,
)


def _paths(node, prefix=()):
    """Every (container, key) location of a JSON tree, as key paths."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield (*prefix, i)
            yield from _paths(v, (*prefix, i))


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_fields_never_crash(short_record, tmp_path, data):
    """Replace (or delete, or perturb) one field anywhere in a valid replay: load_replay either loads it or
    raises ValueError, never anything else."""
    paths = list(_paths(short_record))
    n_edits = data.draw(st.integers(1, 3))
    rec = short_record
    for _ in range(n_edits):
        path = data.draw(st.sampled_from(paths))
        kind = data.draw(st.sampled_from(["replace", "delete", "nudge"]))
        try:
            if kind == "delete":
                rec = _set(rec, path, _DELETE)
            elif kind == "nudge":
                node = rec
                for k in path:
                    node = node[k]
                if isinstance(node, bool) or not isinstance(node, int):
                    continue
                rec = _set(rec, path, node + data.draw(st.sampled_from([-1, 1, 7, -300])))
            else:
                rec = _set(rec, path, data.draw(_JSON))
        except (KeyError, IndexError, TypeError):
            continue  # an earlier edit removed or replaced this location
    try:
        eps = load_replay(_write(tmp_path, rec))
    except ValueError as e:
        assert str(e).startswith("replay ") and "\n" not in str(e)
    else:
        assert eps[0]["states"].shape == (len(rec["steps"]) + 1, eps[0]["states"].shape[1])
