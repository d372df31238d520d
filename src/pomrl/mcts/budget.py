"""The demonstrator's dynamic rollout budget (``demo.budget: adaptive``): more rollouts where it matters.

The paper's footnote: spend more rollouts near bombs and opponents. :class:`AdaptiveBudget` gives every searched
move of a *dangerous* state (:func:`pomrl.mcts.danger.is_danger`) ``ratio`` times the rollouts of a *quiet* one,
and keeps the **mean rollouts per move at the target** ``R`` (``demo.rollouts``), so the total planning cost of
a run is that of the fixed budget. Exactly, per call with the danger flags ``d_1..d_n`` of ``n`` moves:

- ``p``: the share of dangerous moves so far (0.5 before the first call), updated after the call: the plain mean
  over all moves for the first ``1 / alpha = 256`` moves, then an exponential moving average over game-moves
  (rate ``alpha`` per move: ``p <- (1 - alpha)^n p + (1 - (1 - alpha)^n) mean(d)``), so it follows a share that
  drifts as the policy learns;
- ``C = R * moves - spent``: the credit, the rollouts owed so far (positive when under budget);
- ``base = R + C / max(horizon, 2n)`` (``horizon = 100`` moves): the mean this call aims at, with the integral
  correction that pays the credit back over about ``horizon`` moves;
- ``lo = base / (1 + p (ratio - 1))``, ``hi = ratio * lo``: if a share ``p`` of the moves gets ``hi`` and the rest
  ``lo``, the mean is ``base``;
- move ``i`` gets ``round(hi)`` if ``d_i`` else ``round(lo)``, clipped to ``[1, cap]``, ``cap = ceil(2 ratio R)``.

Rounding, clipping and estimation errors all end up in the credit, which the next calls pay back: the running
mean converges to ``R`` (tested: within 1% over 20,000 moves whose danger share changes midway).
"""

from __future__ import annotations

import math

import numpy as np

ALPHA = 1.0 / 256.0
HORIZON = 100
P0 = 0.5


class AdaptiveBudget:
    """Per-move rollout budgets from danger flags (module docstring); ``budgets(danger) -> int64 [n]``."""

    def __init__(self, target: int, ratio: float = 4.0):
        if isinstance(target, bool) or not isinstance(target, int | np.integer) or target < 1:
            raise ValueError(f"rollouts: expected an integer >= 1, got {target!r}")
        if isinstance(ratio, bool) or not isinstance(ratio, int | float) or not math.isfinite(ratio) or ratio < 1:
            raise ValueError(f"adaptive_ratio: expected a number >= 1, got {ratio!r}")
        self.target, self.ratio = int(target), float(ratio)
        self.cap = int(math.ceil(2 * self.ratio * self.target))
        self.share = P0
        self.moves = 0
        self.spent = 0

    def budgets(self, danger: np.ndarray) -> np.ndarray:
        """The budgets of ``n`` moves with danger flags ``danger`` (bool [n]); updates the running figures."""
        d = np.asarray(danger, dtype=np.bool_).reshape(-1)
        n = d.shape[0]
        if n == 0:
            return np.zeros(0, dtype=np.int64)
        credit = self.target * self.moves - self.spent
        base = self.target + credit / max(HORIZON, 2 * n)
        lo = base / (1.0 + self.share * (self.ratio - 1.0))
        out = np.where(d, np.rint(self.ratio * lo), np.rint(lo)).astype(np.int64)
        np.clip(out, 1, self.cap, out=out)
        self.moves += n
        self.spent += int(out.sum())
        if self.moves * ALPHA <= 1.0:
            self.share += (float(d.sum()) - n * self.share) / self.moves
        else:
            keep = (1.0 - ALPHA) ** n
            self.share = keep * self.share + (1.0 - keep) * float(d.mean())
        return out

    @property
    def mean(self) -> float:
        """The mean rollouts per move so far (NaN before the first move)."""
        return self.spent / self.moves if self.moves else math.nan
