"""The ``checkpoint`` agent of :mod:`pomrl.agents.registry` (``pomrl.evaluate``, ``pomrl.play``): a trained policy
read from a training checkpoint, and the batched evaluation that every training run and ``pomrl.evaluate
agent=checkpoint`` use.

Imported by ``pomrl.agents.registry.make_agent("checkpoint", cfg)`` (its ``PLUGINS`` hook); reads ``cfg.ckpt`` (a
checkpoint file, a shipped model, or a run directory, meaning its ``final.pt`` if present, else its ``last.pt``)
and ``cfg.policy_mode`` (``greedy``, the default: the most likely action; ``sample``: draw from the softmax by
inverse CDF with the game's own random stream, so a seeded evaluation is reproducible), and ``cfg.temperature``
(1 by default; a sampled policy draws from ``softmax(logits / temperature)``).

:func:`play_policy_batched` plays all games against a built-in opponent in lockstep: one network forward per
step for every game still running, with play_match's per-game streams (game ``g``: board from stream ``3g``,
the agent in seat ``g % 2`` draws from stream ``3g + 1 + seat``, the opponent from ``3g + 2 - seat``) and one
feature tracker per game (:class:`pomrl.checkpoint.CheckpointPolicy` slots), so it gives game for game what
:func:`pomrl.agents.arena.play_match` gives with :class:`CheckpointAgent` one game at a time, much faster.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numba import njit

from ..agents import MEMORY_SIZE, act, opponent_id, reset_memory
from ..agents.registry import register_agent
from ..checkpoint import CheckpointPolicy, load_policy, policy_from_weights
from ..sim.constants import A_ALIVE, AGENT_FIELDS, OFF_AGENTS, STATE_SIZE, start_mode_id, tie_mode_id
from ..sim.core import is_done, new_workspace, step_ws
from ..sim.generate import reset
from ..sim.rng import make_rngs, uniform

POLICY_MODES = ("greedy", "sample")


def choose_actions(probs: np.ndarray, u: np.ndarray | None) -> np.ndarray:
    """Actions (int64 [n]) from float64 probabilities ``probs`` [n, 6]: the most likely one (``u`` None), or the
    inverse-CDF draw of each row with its uniform ``u[i]`` in [0, 1) (the first action whose cumulative
    probability exceeds ``u * sum``, clipped to the last: ``searchsorted(cumsum, u * sum, side="right")``)."""
    if u is None:
        return probs.argmax(-1).astype(np.int64)
    cdf = np.cumsum(probs, axis=-1)
    below = (cdf <= (u * probs.sum(-1))[:, None]).sum(-1)
    return np.minimum(below, probs.shape[-1] - 1).astype(np.int64)


class CheckpointAgent:
    """``reset(seat, rng)`` / ``act(state) -> int`` around :class:`pomrl.checkpoint.CheckpointPolicy`, plus
    ``play_games`` (all games at once, :func:`play_policy_batched`)."""

    def __init__(
        self,
        ckpt: str,
        sample: bool = False,
        action_filter: str | None = None,
        head: str = "policy",
        temperature: float = 1.0,
    ) -> None:
        self.name = "checkpoint"
        self.ckpt = ckpt
        self.policy = load_policy(
            ckpt, greedy=not sample, action_filter=action_filter, head=head, temperature=temperature
        )
        self.sample = sample
        self.seat = 0
        self.rng = np.zeros(1, dtype=np.uint64)

    def reset(self, seat: int, rng: np.ndarray) -> None:
        self.seat, self.rng = int(seat), rng
        self.policy.reset()

    def act(self, state: np.ndarray) -> int:
        probs = self.policy.probs(state[None], self.seat).double().numpy()
        u = np.array([uniform(self.rng)]) if self.sample else None
        return int(choose_actions(probs, u)[0])

    def play_games(
        self,
        opp: str,
        games: int,
        seed: int,
        start_mode: str,
        tie_mode: str,
        log_every: int = 0,
        log: Callable[[str], None] | None = None,
    ) -> dict[str, np.ndarray]:
        """The games of :func:`pomrl.agents.arena.play_match` against the built-in ``opp``, batched."""
        res = play_policy_batched(
            self.policy, opp, games, seed, start_mode, tie_mode, sample=self.sample, log_every=log_every, log=log
        )
        assert res is not None
        return res


@njit(cache=True)
def _draw_uniforms(rngs, live, out):
    """``out[j] = uniform(rngs[live[j]])`` (each game's own stream advances)."""
    for j in range(live.shape[0]):
        out[j] = uniform(rngs[live[j]])


@njit(cache=True)
def _step_live_games(live, actions, states, prev, seats, opp_kind, opp_mems, opp_rngs, ws, last, done):
    """One step of every game ``g = live[j]``: the agent plays ``actions[j]`` from ``seats[g]``, the built-in
    opponent acts on the same state from the other seat (as in play_match: a dead player plays 0); ``prev[g]``
    keeps the state before the step, ``last[g]`` the two actions, ``done[j]`` whether the game is over."""
    for j in range(live.shape[0]):
        g = live[j]
        s = states[g]
        seat = seats[g]
        a = actions[j] if s[OFF_AGENTS + seat * AGENT_FIELDS + A_ALIVE] != 0 else 0
        o = 0
        if s[OFF_AGENTS + (1 - seat) * AGENT_FIELDS + A_ALIVE] != 0:
            o = act(opp_kind, s, 1 - seat, opp_mems[g], opp_rngs[g])
        a0 = a if seat == 0 else o
        a1 = o if seat == 0 else a
        for i in range(STATE_SIZE):
            prev[g, i] = s[i]
        step_ws(s, a0, a1, ws)
        last[g, 0] = a0
        last[g, 1] = a1
        done[j] = is_done(s)


def play_policy_batched(
    policy: CheckpointPolicy,
    opp: str,
    games: int,
    seed: int,
    start_mode: str,
    tie_mode: str,
    *,
    sample: bool = False,
    stop: Callable[[], bool] | None = None,
    log_every: int = 0,
    log: Callable[[str], None] | None = None,
) -> dict[str, np.ndarray] | None:
    """Play ``games`` games of ``policy`` against the built-in agent ``opp`` in lockstep (module docstring).

    Returns :func:`pomrl.agents.arena.play_match`'s result dict (``agent_time_s``: the time in the batched forwards
    and draws; ``agent_moves``: the agent's moves), or None when ``stop()`` (checked once per step) says so.
    """
    from ..agents.arena import new_match_result, progress_line, record_game_end

    if isinstance(games, bool) or int(games) < 1:
        raise ValueError(f"games: expected an integer >= 1, got {games!r}")
    games = int(games)
    sm, tm, opp_kind = start_mode_id(start_mode), tie_mode_id(tie_mode), opponent_id(opp)
    rngs = make_rngs(seed, 3 * games)
    idx = np.arange(games)
    seats = (idx % 2).astype(np.int64)
    states = np.zeros((games, STATE_SIZE), dtype=np.int16)
    opp_mems = np.zeros((games, MEMORY_SIZE), dtype=np.int16)
    for g in range(games):
        reset(states[g], rngs[3 * g], sm)
        reset_memory(opp_mems[g])
    agent_rngs = rngs[3 * idx + 1 + seats].copy()
    opp_rngs = rngs[3 * idx + 2 - seats].copy()
    prev, last, ws = states.copy(), np.zeros((games, 2), dtype=np.int64), new_workspace()
    out = new_match_result(games)
    policy.reset()
    live = idx.copy()
    agent_time, moves, finished = 0.0, 0, 0
    while live.size:
        if stop is not None and stop():
            return None
        t0 = time.perf_counter()
        probs = policy.probs(states[live], seats[live], slots=live).double().numpy()
        u = None
        if sample:
            u = np.empty(live.size)
            _draw_uniforms(agent_rngs, live, u)
        actions = choose_actions(probs, u)
        agent_time += time.perf_counter() - t0
        moves += live.size
        done = np.zeros(live.size, dtype=np.bool_)
        _step_live_games(live, actions, states, prev, seats, opp_kind, opp_mems, opp_rngs, ws, last, done)
        for g in live[done]:
            record_game_end(out, int(g), states[g], prev[g], int(last[g, 0]), int(last[g, 1]), int(seats[g]), tm)
            finished += 1
            if log is not None and log_every and finished % log_every == 0:
                log(progress_line(out, finished, games, agent_time, moves))
        live = live[~done]
    out["agent_time_s"] = np.float64(agent_time)
    out["agent_moves"] = np.int64(moves)
    return out


def eval_command(
    ckpt: str,
    opp: str,
    games: int,
    seed: int,
    start_mode: str,
    tie_mode: str,
    mode: str,
    action_filter: str | None = None,
    head: str = "policy",
) -> str:
    """The ``python -m pomrl.evaluate`` command that plays the same games with the checkpoint ``ckpt``
    (``action_filter``: the filter the policy acts with, when it is not the checkpoint's own; ``head``: the
    network's head that plays, ``student`` for a student head)."""
    return (
        f"python -m pomrl.evaluate agent=checkpoint ckpt={ckpt} opp={opp} games={games} seed={seed} "
        f"env.start_mode={start_mode} env.tie_mode={tie_mode} policy_mode={mode}"
        + (f" action_filter={action_filter}" if action_filter is not None else "")
        + (f" head={head}" if head != "policy" else "")
    )


def evaluate_weights(
    state_dict: Mapping[str, Any],
    model_cfg: Mapping[str, Any],
    opp: str,
    games: int,
    seed: int,
    start_mode: str,
    tie_mode: str,
    modes: Sequence[str] = POLICY_MODES,
    stop: Callable[[], bool] | None = None,
) -> dict[str, dict[str, Any]] | None:
    """Evaluate the network ``model_cfg`` holding ``state_dict`` (copied first) with each policy mode: ``{mode:
    pomrl.agents.arena.summarize(...) + eval_s}``; None when ``stop()`` interrupted it."""
    from ..agents.arena import summarize

    policy = policy_from_weights(state_dict, model_cfg)
    out = {}
    for mode in modes:
        if mode not in POLICY_MODES:
            raise ValueError(f"policy mode must be one of {list(POLICY_MODES)}, got {mode!r}")
        t0 = time.perf_counter()
        res = play_policy_batched(policy, opp, games, seed, start_mode, tie_mode, sample=mode == "sample", stop=stop)
        if res is None:
            return None
        out[mode] = {**summarize(res), "eval_s": round(time.perf_counter() - t0, 3)}
    return out


def make_checkpoint_agent(cfg: Any) -> CheckpointAgent:
    """The factory registered as ``checkpoint``; ValueError (one line) without ``ckpt`` or with a bad mode."""
    ckpt = cfg.get("ckpt")
    if not ckpt:
        raise ValueError("agent=checkpoint needs ckpt=<checkpoint file or run dir>")
    mode = cfg.get("policy_mode", "greedy")
    if mode not in POLICY_MODES:
        raise ValueError(f"policy_mode must be greedy | sample, got {mode!r}")
    from ..models.actor_critic import ACTION_FILTERS

    action_filter = cfg.get("action_filter", None)
    if action_filter is not None and action_filter not in ACTION_FILTERS:
        raise ValueError(f"action_filter must be null | {' | '.join(ACTION_FILTERS)}, got {action_filter!r}")
    head = cfg.get("head", "policy")  # load_policy checks it (policy | student) before reading the checkpoint
    temperature = cfg.get("temperature", 1.0)  # and this (a finite number > 0)
    return CheckpointAgent(
        str(ckpt), sample=mode == "sample", action_filter=action_filter, head=head, temperature=temperature
    )


register_agent("checkpoint", make_checkpoint_agent)
