"""What the Hogwild workers share: the global model, an Adam whose moments live in shared memory, counters."""

from __future__ import annotations

import multiprocessing as mp
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn


class SharedAdam(torch.optim.Adam):
    """``torch.optim.Adam`` with its state (step, exp_avg, exp_avg_sq) allocated eagerly in shared memory.

    Every worker process steps the same moments (Hogwild: no lock unless the caller takes one). The parameters
    must be shared already (``model.share_memory()``). After :meth:`load_state_dict` (resume) the loaded state
    is moved to shared memory again, so load before starting the workers.
    """

    def __init__(self, params, lr: float = 1e-4, eps: float = 1e-5, weight_decay: float = 1e-5, **kwargs: Any):
        super().__init__(params, lr=lr, eps=eps, weight_decay=weight_decay, foreach=False, **kwargs)
        for group in self.param_groups:
            for p in group["params"]:
                state = self.state[p]
                state["step"] = torch.zeros((), dtype=torch.float32)
                state["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                state["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
        self.share_memory()

    def share_memory(self) -> SharedAdam:
        """Move every state tensor to shared memory (in place); returns self."""
        for state in self.state.values():
            for value in state.values():
                if torch.is_tensor(value):
                    value.share_memory_()
        return self

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Load an Adam state dict (e.g. from a checkpoint) and share the loaded tensors."""
        super().load_state_dict(state_dict)
        self.share_memory()


@dataclass
class SharedCounters:
    """Global counters across processes: env frames (learner steps, all games, all workers), finished episodes,
    optimiser updates (and those of the demonstrator workers, ``demo_updates``), and the stop flag the parent
    raises."""

    frames: Any
    episodes: Any
    updates: Any
    demo_updates: Any
    stop: Any

    def add(self, frames: int, episodes: int, updates: int = 1, demo: bool = False) -> int:
        """Add to the counters (``demo``: the updates were a demonstrator's); returns the new frame count."""
        with self.frames.get_lock():
            self.frames.value += frames
            total = self.frames.value
        if episodes:
            with self.episodes.get_lock():
                self.episodes.value += episodes
        with self.updates.get_lock():
            self.updates.value += updates
        if demo:
            with self.demo_updates.get_lock():
                self.demo_updates.value += updates
        return total

    def demo_fraction(self) -> float:
        """The demonstrators' fraction of all updates so far (0 before the first update)."""
        if self.updates.value <= 0:
            return 0.0
        return self.demo_updates.value / self.updates.value


def make_counters(
    ctx: mp.context.BaseContext, frames: int = 0, episodes: int = 0, updates: int = 0, demo_updates: int = 0
):
    """Counters (64-bit ``mp.Value``) starting at the given values (a resumed run continues its counts)."""
    return SharedCounters(
        frames=ctx.Value("q", frames),
        episodes=ctx.Value("q", episodes),
        updates=ctx.Value("q", updates),
        demo_updates=ctx.Value("q", demo_updates),
        stop=ctx.Event(),
    )


def demo_share_weight(target: float, fraction: float) -> float:
    """The weight of a demonstrator's loss that makes the demonstrators' pushes weigh ``target`` of all pushes
    when they make ``fraction`` of the updates: ``w f / (w f + 1 - f) = target``, i.e.
    ``w = target (1 - f) / (f (1 - target))``, capped at 1 (a demonstrator is never up-weighted); 1 when
    ``target`` is 0 (the rule is off) or before any update."""
    if target <= 0 or fraction <= 0:
        return 1.0
    return min(1.0, target * (1.0 - fraction) / (fraction * (1.0 - target)))


def push_gradients(local: nn.Module, shared: nn.Module) -> None:
    """Point the shared parameters' ``.grad`` at the local gradients (re-pointed on every update: each backward
    allocates new grad tensors, so assigning once would go stale)."""
    for lp, gp in zip(local.parameters(), shared.parameters()):
        gp._grad = lp.grad
