"""The agent registry of :mod:`pomrl.evaluate` and :mod:`pomrl.play`: :func:`make_agent` ``(name, cfg) -> Agent``,
where an agent has ``reset(seat, rng)`` (start of a game: its seat and its ``uint64[1]`` random stream for this
game) and ``act(state) -> int`` (the state before the step; never modified).

Built in: ``mcts`` (UCT with the ``demo`` group's parameters, ``demo.opponent_model`` included, backing up rewards
under the env's tie mode) and the kinds of :data:`pomrl.agents.OPPONENTS` (``static``, ``random``, ``simple``,
``safe_random``). Other rooms add agents with :func:`register_agent`; the modules named in :data:`PLUGINS` are
imported on first use of their agent name (``checkpoint``, for the training code). This module is never run as
a script, so there is one registry whichever entry point runs.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from .policy import OPPONENTS


class Agent(Protocol):
    def reset(self, seat: int, rng: np.ndarray) -> None: ...

    def act(self, state: np.ndarray) -> int: ...


AgentFactory = Callable[[Any], Agent]
AGENTS: dict[str, AgentFactory] = {}
#: agent name -> module that calls register_agent(name, ...) when imported (agents owned by other rooms)
PLUGINS: dict[str, str] = {"checkpoint": "pomrl.a3c.checkpoint_agent"}


def register_agent(name: str, factory: AgentFactory) -> None:
    """Make ``make_agent(name, cfg)`` call ``factory(cfg)`` (``cfg``: the whole evaluate config)."""
    AGENTS[name] = factory


def make_agent(name: str, cfg: Any) -> Agent:
    """Build the agent ``name`` from the evaluate config; ValueError (one line) for an unknown name."""
    if name not in AGENTS and name in PLUGINS:
        try:
            importlib.import_module(PLUGINS[name])
        except ImportError as e:
            raise ValueError(f"agent {name!r} is not available ({PLUGINS[name]}: {e})") from None
    if name not in AGENTS:
        raise ValueError(f"unknown agent {name!r}; expected one of {sorted(set(AGENTS) | set(PLUGINS))}")
    return AGENTS[name](cfg)


class BuiltinAgent:
    """One of the compiled agents of :mod:`pomrl.agents` (static, random, simple, safe_random)."""

    def __init__(self, name: str):
        from . import MEMORY_SIZE, opponent_id

        self.name = name
        self.kind = opponent_id(name)
        self.mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
        self.seat = 0
        self.rng = np.zeros(1, dtype=np.uint64)

    def reset(self, seat: int, rng: np.ndarray) -> None:
        from . import reset_memory

        self.seat, self.rng = int(seat), rng
        reset_memory(self.mem)

    def act(self, state: np.ndarray) -> int:
        from . import act

        return int(act(self.kind, state, self.seat, self.mem, self.rng))


class MCTSAgent:
    """UCT (:class:`pomrl.mcts.UCTSearch`) drawing from the game's stream for its seat."""

    def __init__(
        self,
        rollouts: int,
        depth: int,
        c: float,
        tie_mode: str,
        opponent_model: str = "random",
        rollout_opponent_model: str | None = None,
        rollout_self: str = "random",
        tie_break: str = "first",
    ):
        from ..mcts import UCTSearch

        self.name = "mcts"
        self.search = UCTSearch(
            rollouts,
            depth,
            c,
            tie_mode,
            opponent=opponent_model,
            rollout_opponent=rollout_opponent_model,
            rollout_self=rollout_self,
            tie_break=tie_break,
        )
        self.seat = 0
        self.rng = np.zeros((1, 1), dtype=np.uint64)

    def reset(self, seat: int, rng: np.ndarray) -> None:
        self.seat, self.rng = int(seat), rng.reshape(1, 1)

    def act(self, state: np.ndarray) -> int:
        return int(self.search.search(state[None], [self.seat], rngs=self.rng).action[0])


def _make_mcts(cfg: Any) -> Agent:
    demo = cfg.demo
    from ..mcts.uct import ROLLOUT_SELF

    rollout_self = str(demo.get("rollout_policy", "random"))
    if rollout_self not in ROLLOUT_SELF:
        raise ValueError(
            f"demo.rollout_policy={rollout_self!r}: evaluate runs UCT with random (the paper) or safe_random "
            "rollouts only (network rollouts need a trained network)"
        )
    model = str(demo.get("opponent_model", "random"))
    rollout_model = cfg.get("rollout_opponent_model", None)
    rollout_model = None if rollout_model is None else str(rollout_model)
    if "learned" in (model, rollout_model):
        raise ValueError(
            "demo.opponent_model=learned is trained during training only: agent=mcts takes "
            f"{' | '.join(sorted(OPPONENTS))} (the real opponent: demo.opponent_model=${{opp.name}})"
        )
    tie_break = str(demo.get("tie_break", "first"))
    return MCTSAgent(
        demo.rollouts, demo.depth, float(demo.c), cfg.env.tie_mode, model, rollout_model, rollout_self, tie_break
    )


register_agent("mcts", _make_mcts)
for _name in OPPONENTS:
    register_agent(_name, lambda cfg, _n=_name: BuiltinAgent(_n))
