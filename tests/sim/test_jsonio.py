"""State JSON in and out, in both formats, and clear errors on malformed input."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pomrl.sim.jsonio import state_from_json, state_from_reference_json, state_to_json, state_to_reference_json

DATA = Path(__file__).resolve().parents[1] / "data"
EXAMPLE = json.loads((DATA / "example_reference_json_state.json").read_text())


def test_reference_format_matches_trace_format():
    a = state_from_reference_json(EXAMPLE["reference_get_json_info"])
    b = state_from_json(EXAMPLE["native_equivalent"])
    assert np.array_equal(a, b)
    out = state_to_reference_json(a)
    assert all(isinstance(v, str) for v in out.values())
    assert json.loads(out["board"]) == EXAMPLE["native_equivalent"]["board"]
    assert np.array_equal(state_from_reference_json(out), a)


GOOD = EXAMPLE["native_equivalent"]


def mutate(path, value):
    d = copy.deepcopy(GOOD)
    node = d
    for k in path[:-1]:
        node = node[k]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


@pytest.mark.parametrize(
    "path,value,field",
    [
        (("board",), KeyError, "board"),
        (("step_count",), "3", "step_count"),
        (("board", 2, 3), 12, "board[2][3]"),
        (("board", 2, 3), 5.5, "board[2][3]"),
        (("board", 2), [0, 0], "board[2]"),
        (("agents", 0, "position"), [8, 1], "agents[0].position[0]"),
        (("agents", 1, "ammo"), -1, "agents[1].ammo"),
        (("agents", 1, "can_kick"), "yes", "agents[1].can_kick"),
        (("agents", 0, "agent_id"), 1, "agents[0].agent_id"),
        (
            ("bombs",),
            [{"position": [1, 1], "bomber_id": 0, "life": 5, "blast_strength": 2, "moving_direction": 7}],
            "bombs[0].moving_direction",
        ),
        (
            ("bombs",),
            [{"position": [1, 1], "bomber_id": 0, "life": 5, "blast_strength": 2}] * 2,
            "bombs[0].moving_direction",
        ),
        (
            ("bombs",),
            [{"position": [1, 1], "bomber_id": 0, "life": 5, "blast_strength": 2, "moving_direction": None}] * 33,
            "bombs",
        ),
        (("flames",), [{"position": [1, -1], "life": 1}], "flames[0].position[1]"),
        (("flames",), [{"position": [1, 1], "life": 3}], "flames[0].life"),
        (("items",), [[[1, 1], 4]], "items[0][1]"),
        (("items",), [[1, 1]], "items[0][0]"),
    ],
)
def test_malformed_state_names_the_field(path, value, field):
    with pytest.raises(ValueError) as e:
        state_from_json(mutate(path, value))
    assert str(e.value).startswith(field), str(e.value)


def test_malformed_reference_json_names_the_field():
    bad = dict(EXAMPLE["reference_get_json_info"], bombs="[{]")
    with pytest.raises(ValueError, match=r"^bombs: not valid JSON"):
        state_from_reference_json(bad)
    with pytest.raises(ValueError, match=r"^board_size"):
        state_from_reference_json(dict(EXAMPLE["reference_get_json_info"], board_size="11"))


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 20) | st.floats(allow_nan=False) | st.text(max_size=3),
    lambda children: st.lists(children, max_size=9) | st.dictionaries(st.text(max_size=5), children, max_size=4),
    max_leaves=30,
)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(["step_count", "board", "agents", "bombs", "flames", "items"]), json_values)
def test_fuzzed_fields_raise_value_error_or_load(field, value):
    d = copy.deepcopy(GOOD)
    d[field] = value
    try:
        s = state_from_json(d)
    except ValueError:
        return
    assert np.array_equal(state_from_json(state_to_json(s)), s)
