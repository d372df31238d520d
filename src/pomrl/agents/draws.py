"""The uniform source of the built-in agents: a live splitmix64 stream or a replay tape, in one array type.

Every agent decision takes a ``uint64`` array ``src``:

* ``src.shape == (1,)``: a :mod:`pomrl.sim.rng` stream; :func:`draw` returns ``uniform(src)``.
* longer: a replay tape ``[cursor, K, u_0 .. u_{K-1}, n_0 .. n_{K-1}]`` where each ``u_i`` is a uniform
  stored as an integer ``floor(u * 2**53)`` (Python's ``random.random()`` values are exactly such multiples
  of 2**-53). Each :func:`draw` returns the next stored uniform and writes the kind of draw it was into
  ``n_i`` (0 for a ``random()``, ``n`` for a choice among ``n``) so the caller can check it against the
  recording. Draws past the end return 0.5 and still advance the cursor, so an over-long decision shows up
  as ``cursor > K``.

A ``random()`` is ``draw(src, 0)``; a ``choice`` among ``n`` options is ``int(draw(src, n) * n)``, which is
how a recorded ``["choice", n, idx]`` replays from the uniform ``(idx + 0.5) / n``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pomrl.sim.rng import uniform

_TWO53 = 9007199254740992.0
_INV53 = 1.0 / _TWO53


@njit(cache=True, inline="always")
def draw(src, n):
    """The next uniform in [0, 1) from ``src``; ``n`` names the draw (0 = random(), n = choice among n)."""
    if src.shape[0] == 1:
        return uniform(src)
    cur = src[0]
    k = src[1]
    src[0] = cur + np.uint64(1)
    if cur >= k:
        return 0.5
    src[2 + k + cur] = np.uint64(n)
    return float(src[2 + cur]) * _INV53


@njit(cache=True, inline="always")
def choice(src, n):
    """An index uniform in [0, n) (the reference's ``random.choice`` over an ``n``-element list)."""
    return int(draw(src, n) * n)


def make_tape(draws: list) -> np.ndarray:
    """A replay tape from recorded draws ``[["random", v, ...] | ["choice", n, idx, ...], ...]``.

    Raises ValueError on a malformed entry.
    """
    k = len(draws)
    tape = np.zeros(2 + 2 * k, dtype=np.uint64)
    tape[1] = k
    for i, d in enumerate(draws):
        if not isinstance(d, (list, tuple)) or len(d) < 2:
            raise ValueError(f"rng draw {i}: expected ['random', v] or ['choice', n, idx], got {d!r}")
        if d[0] == "random":
            v = float(d[1])
            if not 0.0 <= v < 1.0:
                raise ValueError(f"rng draw {i}: random value {v} not in [0, 1)")
            tape[2 + i] = int(v * _TWO53)
        elif d[0] == "choice":
            if len(d) < 3:
                raise ValueError(f"rng draw {i}: choice needs n and idx, got {d!r}")
            n, idx = int(d[1]), int(d[2])
            if not 0 <= idx < n:
                raise ValueError(f"rng draw {i}: choice index {idx} not in [0, {n})")
            tape[2 + i] = int((idx + 0.5) / n * _TWO53)
        else:
            raise ValueError(f"rng draw {i}: unknown kind {d[0]!r} (expected 'random' or 'choice')")
    return tape


def tape_problems(tape: np.ndarray, draws: list) -> list[str]:
    """After a replayed decision: what differs between the draws it made and the recorded ``draws``."""
    k = int(tape[1])
    used = int(tape[0])
    out = []
    if used != k:
        out.append(f"used {used} draws, recorded {k}")
    for i in range(min(used, k)):
        want = 0 if draws[i][0] == "random" else int(draws[i][1])
        got = int(tape[2 + k + i])
        if got != want:
            made = "random()" if got == 0 else f"choice({got})"
            out.append(f"draw {i}: made {made}, recorded {draws[i][:2]}")
            break
    return out
