"""Speed of the UCT search: ``python -m pomrl.bench --only mcts``.

Figures (one core, numba, depth 25, C = sqrt(2), paper tie mode):

- ``mcts_move_ms_75`` / ``mcts_move_ms_150``: milliseconds per move (one search) at 75 / 150 rollouts, averaged
  over a fixed set of mid-game positions, median of repeats.
- ``mcts_rollouts_per_s``: iterations (selection + expansion + rollout + backup) per second at 150 rollouts.
- research options (issue 12, ``docs/mcts.md``), each at 75 rollouts on the same positions:
  ``mcts_move_ms_75_safe`` (``action_filter: safe``, the root filter), ``mcts_move_ms_75_adaptive`` (``budget:
  adaptive``, ratio 4, the controller's per-move budgets with the positions' danger flags; mean 75 per move),
  ``mcts_move_ms_75_learned`` (``opponent_model: learned``, the compiled network with random weights in the
  tree and the rollouts), ``mcts_move_ms_75_safe_rollouts`` (``rollout_policy: safe_random``, the searcher's
  rollout moves drawn as safe_random draws them); ``safe_mask_us`` / ``is_danger_us``: microseconds per
  :func:`pomrl.agents.safe_random.safe_action_mask` / :func:`pomrl.mcts.danger.is_danger` call on the positions.
- where a move's time goes: ``mcts_playouts_ms_75``, 75 uniformly random playouts of both players from each
  position (state copy, then steps to the end of the game or 25 steps; compiled, the search's own primitives, no
  tree) in ms per position, i.e. the search without its tree, and ``mcts_playout_steps``, their mean length.

The positions come from real games: UCT(75) against UCT(75) from freshly generated paper-mode boards, sampled
at steps 10, 25 and 40 of each game (both players alive), one game after another until there are enough.
"""

from __future__ import annotations

import time

import numpy as np

from ..agents.memory import MEMORY_SIZE
from ..agents.safe_random import safe_action_mask_batch
from ..sim.benchmark import random_rollouts
from ..sim.constants import OFF_STEP, START_RANDOM_CORNERS, STATE_SIZE
from ..sim.core import is_done, new_state, new_workspace, step
from ..sim.generate import reset
from ..sim.rng import make_rng
from .budget import AdaptiveBudget
from .danger import is_danger_batch
from .opponent_model import DEFAULT_HIDDEN, num_weights
from .uct import UCTSearch

_SAMPLE_STEPS = (10, 25, 40)


def midgame_states(n: int = 24, seed: int = 0) -> np.ndarray:
    """``n`` mid-game positions [n, S] from UCT(75)-vs-UCT(75) games (see the module docstring)."""
    out = []
    players = [UCTSearch(75, seed=seed * 2 + 1), UCTSearch(75, seed=seed * 2 + 2)]
    game = 0
    while len(out) < n:
        s = new_state()
        reset(s, make_rng(seed * 1000 + game), START_RANDOM_CORNERS)
        game += 1
        while not is_done(s) and len(out) < n:
            a0 = int(players[0].search(s, 0).action[0])
            a1 = int(players[1].search(s, 1).action[0])
            step(s, a0, a1)
            if s[OFF_STEP] in _SAMPLE_STEPS and not is_done(s):
                out.append(s.copy())
    return np.stack(out).astype(np.int16).reshape(n, STATE_SIZE)


def random_playouts(states: np.ndarray, playouts: int, repeats: int, depth: int = 25) -> tuple[float, float]:
    """(ms for ``playouts`` uniformly random playouts from one of ``states``, averaged over the states, median of
    ``repeats``; their mean length in steps)."""
    st, ws, rng = new_state(), new_workspace(), make_rng(0)
    n = playouts * len(states)  # the same count from every state: the roots are taken in turn
    random_rollouts(states[:1], 1, depth, rng, ws, st)  # compile
    per_state, steps = [], 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        steps = random_rollouts(states, n, depth, rng, ws, st)
        per_state.append((time.perf_counter() - t0) / len(states) * 1e3)
    return float(np.median(per_state)), steps / n


def _ms_per_move(states: np.ndarray, rollouts: int, repeats: int, budget=None, **options) -> float:
    """Milliseconds per move; ``budget(b) -> int64 [1]`` (optional) gives move ``b``'s rollouts."""
    search = UCTSearch(rollouts, seed=0, max_rollouts=4 * rollouts if budget else None, **options)
    one = states[:1]
    search.search(one, [0])  # compile / warm the workspace
    per_repeat = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for b in range(states.shape[0]):
            search.search(states[b : b + 1], [b % 2], budgets=budget(b) if budget else None)
        per_repeat.append((time.perf_counter() - t0) / states.shape[0])
    return float(np.median(per_repeat) * 1e3)


def _us_per_call(states: np.ndarray, fn, repeats: int) -> float:
    """Microseconds per state of ``fn(states, seats)`` (a batch call over the positions)."""
    seats = np.arange(states.shape[0], dtype=np.int64) % 2
    fn(states, seats)  # compile
    per_repeat = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(50):
            fn(states, seats)
        per_repeat.append((time.perf_counter() - t0) / (50 * states.shape[0]))
    return float(np.median(per_repeat) * 1e6)


def research_figures(states: np.ndarray, repeats: int) -> dict:
    """The research options' figures (module docstring) on ``states``."""
    seats = np.arange(states.shape[0], dtype=np.int64) % 2
    danger = np.zeros(states.shape[0], dtype=np.bool_)
    is_danger_batch(states, seats, danger)
    ctl = AdaptiveBudget(75, ratio=4.0)
    weights = np.random.default_rng(0).normal(0.0, 0.1, num_weights(DEFAULT_HIDDEN)).astype(np.float32)
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    masks = np.zeros((states.shape[0], 6), dtype=np.bool_)
    flags = np.zeros(states.shape[0], dtype=np.bool_)
    return {
        "mcts_move_ms_75_safe": _ms_per_move(states, 75, repeats, action_filter="safe"),
        "mcts_move_ms_75_adaptive": _ms_per_move(states, 75, repeats, budget=lambda b: ctl.budgets(danger[b : b + 1])),
        "mcts_move_ms_75_learned": _ms_per_move(states, 75, repeats, opponent="learned", opponent_weights=weights),
        "mcts_move_ms_75_safe_rollouts": _ms_per_move(states, 75, repeats, rollout_self="safe_random"),
        "safe_mask_us": _us_per_call(states, lambda s, q: safe_action_mask_batch(s, q, mem, masks), repeats),
        "is_danger_us": _us_per_call(states, lambda s, q: is_danger_batch(s, q, flags), repeats),
        "danger_share": float(danger.mean()),
    }


def run(quick: bool = False) -> dict:
    """The mcts figures (see the module docstring); ``quick`` uses fewer positions and repeats."""
    states = midgame_states(8 if quick else 24)
    repeats = 3 if quick else 7
    ms75 = _ms_per_move(states, 75, repeats)
    ms150 = _ms_per_move(states, 150, repeats)
    research = research_figures(states, repeats)
    playouts_ms, playout_len = random_playouts(states, 75, repeats)
    ms = {"unit": "ms", "target": None, "reference": "mcts_move_ms_75 (same positions, fixed budget, random opponent)"}
    us = {"unit": "us", "target": None, "reference": None}
    return {
        "mcts_move_ms_75": {
            "value": ms75,
            "unit": "ms",
            "target": "<= 0.25",
            "reference": "toy numba model 0.15 ms (torchrl-notes §4)",
        },
        "mcts_move_ms_150": {
            "value": ms150,
            "unit": "ms",
            "target": "<= 0.5",
            "reference": "toy numba model 0.30 ms (torchrl-notes §4)",
        },
        "mcts_rollouts_per_s": {
            "value": 150.0 / (ms150 / 1e3),
            "unit": "1/s",
            "target": None,
            "reference": "reference Python ~1.6K depth-25 rollouts/s; C++ ~420K",
        },
        "mcts_playouts_ms_75": {
            "value": playouts_ms,
            "unit": "ms",
            "target": None,
            "reference": "75 random playouts from each position, no tree (compare mcts_move_ms_75)",
        },
        "mcts_playout_steps": {
            "value": playout_len,
            "unit": "steps",
            "target": None,
            "reference": "their mean length (depth 25)",
        },
        **{k: {"value": research[k], **ms} for k in research if k.startswith("mcts_move_ms_75_")},
        **{k: {"value": research[k], **us} for k in ("safe_mask_us", "is_danger_us")},
    }
