"""The ``checkpoint`` agent of :mod:`pomrl.evaluate`: a trained policy read from a training checkpoint.

Imported by ``pomrl.evaluate.make_agent("checkpoint", cfg)`` (its ``PLUGINS`` hook); reads ``cfg.ckpt`` (a
checkpoint file or a run directory, meaning its ``last.pt``) and ``cfg.policy_mode`` (``greedy``, the default:
the most likely action; ``sample``: draw from the softmax with the game's own random stream, so a seeded
evaluation is reproducible).
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from ..checkpoint import load_policy


class CheckpointAgent:
    """``reset(seat, rng)`` / ``act(state) -> int`` around :class:`pomrl.checkpoint.CheckpointPolicy`."""

    def __init__(self, ckpt: str, sample: bool = False) -> None:
        self.name = "checkpoint"
        self.policy = load_policy(ckpt, greedy=not sample)
        self.sample = sample
        self.seat = 0
        self.rng = np.zeros(1, dtype=np.uint64)

    def reset(self, seat: int, rng: np.ndarray) -> None:
        self.seat, self.rng = int(seat), rng
        self.policy.reset()

    def act(self, state: np.ndarray) -> int:
        probs = self.policy.probs(state[None], self.seat)[0].double().numpy()
        if not self.sample:
            return int(probs.argmax())
        from ..sim.rng import uniform

        u = uniform(self.rng)
        return int(min(np.searchsorted(np.cumsum(probs), u * probs.sum(), side="right"), len(probs) - 1))


def make_checkpoint_agent(cfg: Any) -> CheckpointAgent:
    """The factory registered as ``checkpoint``; ValueError (one line) without ``ckpt`` or with a bad mode."""
    ckpt = cfg.get("ckpt")
    if not ckpt:
        raise ValueError("agent=checkpoint needs ckpt=<checkpoint file or run dir>")
    mode = cfg.get("policy_mode", "greedy")
    if mode not in ("greedy", "sample"):
        raise ValueError(f"policy_mode must be greedy | sample, got {mode!r}")
    return CheckpointAgent(str(ckpt), sample=mode == "sample")


def _register() -> None:
    """Register with every loaded copy of the evaluate module: under ``python -m pomrl.evaluate`` the running
    registry is ``__main__``, not the ``pomrl.evaluate`` that an import here would create."""
    from .. import evaluate

    copies = {id(evaluate): evaluate}
    main = sys.modules.get("__main__")
    if getattr(getattr(main, "__spec__", None), "name", None) == "pomrl.evaluate":
        copies[id(main)] = main
    for mod in copies.values():
        mod.register_agent("checkpoint", make_checkpoint_agent)


_register()
