"""Speed of the UCT search: ``python -m pomrl.bench --only mcts``.

Figures (one core, numba, depth 25, C = sqrt(2), paper tie mode):

- ``mcts_move_ms_75`` / ``mcts_move_ms_150``: milliseconds per move (one search) at 75 / 150 rollouts, averaged
  over a fixed set of mid-game positions, median of repeats.
- ``mcts_rollouts_per_s``: iterations (selection + expansion + rollout + backup) per second at 150 rollouts.

The positions come from real games: UCT(75) against UCT(75) from freshly generated paper-mode boards, sampled
at steps 10, 25 and 40 of each game (both players alive), one game after another until there are enough.
"""

from __future__ import annotations

import time

import numpy as np

from ..sim.constants import OFF_STEP, START_RANDOM_CORNERS, STATE_SIZE
from ..sim.core import is_done, new_state, step
from ..sim.generate import reset
from ..sim.rng import make_rng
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
            a0 = int(players[0].search(s, 0)[0][0])
            a1 = int(players[1].search(s, 1)[0][0])
            step(s, a0, a1)
            if s[OFF_STEP] in _SAMPLE_STEPS and not is_done(s):
                out.append(s.copy())
    return np.stack(out).astype(np.int16).reshape(n, STATE_SIZE)


def _ms_per_move(states: np.ndarray, rollouts: int, repeats: int) -> float:
    search = UCTSearch(rollouts, seed=0)
    one = states[:1]
    search.search(one, [0])  # compile / warm the workspace
    per_repeat = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for b in range(states.shape[0]):
            search.search(states[b : b + 1], [b % 2])
        per_repeat.append((time.perf_counter() - t0) / states.shape[0])
    return float(np.median(per_repeat) * 1e3)


def run(quick: bool = False) -> dict:
    """The mcts figures (see the module docstring); ``quick`` uses fewer positions and repeats."""
    states = midgame_states(8 if quick else 24)
    repeats = 3 if quick else 7
    ms75 = _ms_per_move(states, 75, repeats)
    ms150 = _ms_per_move(states, 150, repeats)
    return {
        "mcts_move_ms_75": {
            "value": ms75,
            "unit": "ms",
            "target": "<= 1",
            "reference": "toy numba model 0.15 ms (torchrl-notes §4)",
        },
        "mcts_move_ms_150": {
            "value": ms150,
            "unit": "ms",
            "target": "<= 2",
            "reference": "toy numba model 0.30 ms (torchrl-notes §4)",
        },
        "mcts_rollouts_per_s": {
            "value": 150.0 / (ms150 / 1e3),
            "unit": "1/s",
            "target": None,
            "reference": "reference Python ~1.6K depth-25 rollouts/s; C++ ~420K",
        },
    }
