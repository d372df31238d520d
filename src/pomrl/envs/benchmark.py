"""Env throughput: ``python -m pomrl.bench --only env`` (one torch thread, one core).

* ``env_frames_per_s_b1`` / ``env_frames_per_s_b64``: frames (game steps) per second through
  ``MiniPommermanEnv.step_and_maybe_reset`` with uniform random learner actions against the static opponent,
  finished games reset on the fly (torchrl's partial reset). Actions are drawn up front, outside the timing.
* ``env_raw_frames_per_s_b64`` (and ``_b1``): the same games (same seeds, same actions) through the compiled core
  alone (:func:`pomrl.envs.games.step_games_nb` + :func:`~pomrl.envs.games.reset_games_nb`, i.e. sim step,
  opponent, rewards, trackers, features and mask, into preallocated buffers): what the env costs without torchrl.
* ``env_overhead_ratio_b64``: raw frames/s over env frames/s at B=64.
* ``env_frames_per_s_b64_stop`` / ``env_raw_frames_per_s_b64_stop``: the same at B=64 with the learner always
  playing Stop, so that no game ends before the 800-step limit: the per-step cost without torchrl's partial
  resets (with random actions a game ends about every 30 steps, so ~90% of the B=64 calls also run a reset).

Each figure is the median over repeats.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from .games import make_games, new_outputs, reset_games_nb, step_games_nb, view_outputs
from .mini_pommerman import MiniPommermanEnv


def _raw_loop(B: int, actions: np.ndarray) -> float:
    """Seconds for ``len(actions)`` batched steps (with resets of finished games) through the compiled core."""
    g = make_games(B, "static", "random_corners", "paper", "random", seed=0)
    out = new_outputs(B)
    views = view_outputs(out)  # the output arrays by keyword, built once
    ones = np.ones(B, dtype=np.bool_)

    def reset(mask):
        reset_games_nb(
            reset_mask=mask, start_mode=g.start_mode, learner_seat=g.learner_seat, states=g.states, seats=g.seats,
            board_rngs=g.board_rngs, seat_rngs=g.seat_rngs, opp_mems=g.opp_mems, trackers=g.trackers,
            ep_return=g.ep_return, **views,
        )  # fmt: skip

    reset(ones)
    t0 = time.perf_counter()
    for t in range(actions.shape[0]):
        step_games_nb(
            actions=actions[t], opp_kind=g.opp_kind, tie_mode=g.tie_mode, states=g.states, scratch=g.scratch,
            seats=g.seats, opp_mems=g.opp_mems, opp_rngs=g.opp_rngs, trackers=g.trackers, ep_return=g.ep_return,
            ws=g.ws, **views,
        )  # fmt: skip
        d = out.done[:, 0]
        if d.any():
            reset(d.copy())
    return time.perf_counter() - t0


def _env_loop(B: int, actions: torch.Tensor) -> float:
    """Seconds for ``len(actions)`` calls of ``env.step_and_maybe_reset``."""
    env = MiniPommermanEnv(num_envs=B, opponent="static", seed=0)
    td = env.reset()
    t0 = time.perf_counter()
    for t in range(actions.shape[0]):
        td.set("action", actions[t])
        _, td = env.step_and_maybe_reset(td)
    return time.perf_counter() - t0


def measure(B: int, steps: int, repeats: int, stop: bool = False) -> tuple[float, float]:
    """(env frames/s, raw frames/s) at batch ``B``: medians over ``repeats`` runs of ``steps`` batched steps with
    uniform random learner actions (or all Stop with ``stop``)."""
    rng = np.random.default_rng(B)
    acts = rng.integers(0, 6, size=(steps, B), dtype=np.int64)
    if stop:
        acts[:] = 0
    acts_t = torch.from_numpy(acts)
    _raw_loop(B, acts[:20])  # warm up (compilation)
    _env_loop(B, acts_t[:20])
    raw = [steps * B / _raw_loop(B, acts) for _ in range(repeats)]
    env = [steps * B / _env_loop(B, acts_t) for _ in range(repeats)]
    return float(np.median(env)), float(np.median(raw))


def run(quick: bool = False) -> dict:
    """The env figures (see the module docstring)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        repeats = 3 if quick else 7
        env1, raw1 = measure(1, 500 if quick else 5000, repeats)
        env64, raw64 = measure(64, 100 if quick else 1000, repeats)
        env64s, raw64s = measure(64, 100 if quick else 1000, repeats, stop=True)
    finally:
        torch.set_num_threads(threads)
    return {
        "env_frames_per_s_b1": {"value": env1, "unit": "frames/s", "target": None, "reference": "ref Python ~13K/s"},
        "env_frames_per_s_b64": {"value": env64, "unit": "frames/s", "target": ">= 150,000", "reference": None},
        "env_raw_frames_per_s_b1": {"value": raw1, "unit": "frames/s", "target": None, "reference": None},
        "env_raw_frames_per_s_b64": {"value": raw64, "unit": "frames/s", "target": None, "reference": None},
        "env_overhead_ratio_b64": {"value": raw64 / env64, "unit": "x", "target": "<= 3", "reference": None},
        "env_frames_per_s_b64_stop": {"value": env64s, "unit": "frames/s", "target": None, "reference": None},
        "env_raw_frames_per_s_b64_stop": {"value": raw64s, "unit": "frames/s", "target": None, "reference": None},
    }
