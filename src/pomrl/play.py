"""Watch a game: ``python -m pomrl.play [agent=simple opp=simple seed=0 gif=PATH replay=PATH ascii=true fps=4]``.

Plays ``games`` games of ``agent`` against ``opp`` (config ``pomrl/conf/play.yaml`` with the groups ``env``, ``opp``,
``demo``; agents come from :func:`pomrl.agents.registry.make_agent`, so every agent of ``pomrl.evaluate`` works here,
``checkpoint`` with ``ckpt=PATH`` included). Seats and random streams follow ``pomrl.evaluate``: with
``seat=alternate`` game ``g`` puts the agent in seat ``g % 2`` (game 0: the agent is agent 0, drawn blue), its
board comes from stream ``3g`` and seat ``k``'s agent draws from stream ``3g + 1 + k`` of
``make_rngs(seed, 3 * games)``; so game ``g`` here is game ``g`` of ``pomrl.evaluate`` with the same seed.

With ``ascii=true`` the terminal is cleared and redrawn after every step (``fps`` redraws per second, 0 = no
delay): a header (game, who plays which seat, modes), the board of :func:`pomrl.sim.ascii.render` with its legend
(agent stats, bombs, flames, hidden items, the joint action just taken). After each game one line gives the
result, and the last line is ``play: W/L/T = w/l/t over n games`` (from the agent's side, under the env's tie
mode). ``gif=PATH`` writes the game as an animated GIF of :func:`pomrl.sim.render.render_rgb` frames (one per
state: the start and every step; ``games > 1``: ``PATH_<g>.gif``), ``replay=PATH`` saves every game as a replay
(:mod:`pomrl.replay`, the reference trace format, checked by ``python -m pomrl.sim.conformance PATH``).

``replay_in=PATH`` watches the games of a saved replay instead of playing (redraw and/or GIF, nothing is
played; the file is validated and every step re-simulated first).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .agents.registry import make_agent
from .cli import check_choices_or_exit, fail
from .config import CONF_DIR, check_renamed

CLEAR = "\x1b[H\x1b[2J"


def gif_path(path: str | Path, game: int, games: int) -> Path:
    """Where game ``game`` of ``games`` goes: ``path`` itself for one game, else ``<stem>_<game><suffix>``;
    creates the parent folder."""
    path = Path(path)
    path = path if games == 1 else path.with_name(f"{path.stem}_{game}{path.suffix or '.gif'}")
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def play_game(
    agent: Any,
    opp: Any,
    seat: int,
    streams: tuple[np.ndarray, np.ndarray, np.ndarray],
    start_mode: str,
    max_steps: int = 800,
    on_step: Callable[[np.ndarray, tuple[int, int] | None], None] | None = None,
) -> tuple[np.ndarray, list[tuple[int, int]], list[np.ndarray]]:
    """Play one game: ``agent`` in ``seat``, ``opp`` in the other; ``streams`` = (board stream, seat 0's agent
    stream, seat 1's agent stream), each a ``uint64[1]``. Stops when the game is done or after ``max_steps``
    steps. ``on_step(state, joint_action)`` is called on the start state (action None) and after every step.
    Returns (start state, joint actions, state after each step)."""
    from .sim.constants import A_ALIVE, AGENT_FIELDS, OFF_AGENTS, start_mode_id
    from .sim.core import is_done, new_state, new_workspace, step_ws
    from .sim.generate import reset

    s, ws = new_state(), new_workspace()
    reset(s, streams[0], start_mode_id(start_mode))
    agent.reset(seat, streams[1 + seat])
    opp.reset(1 - seat, streams[2 - seat])
    players = (agent, opp) if seat == 0 else (opp, agent)
    init = s.copy()
    if on_step is not None:
        on_step(s, None)
    actions, states = [], []
    while not is_done(s) and len(states) < max_steps:
        acts = tuple(int(players[p].act(s)) if s[OFF_AGENTS + p * AGENT_FIELDS + A_ALIVE] != 0 else 0 for p in (0, 1))
        step_ws(s, acts[0], acts[1], ws)
        actions.append(acts)
        states.append(s.copy())
        if on_step is not None:
            on_step(s, acts)
    return init, actions, states


def result_line(record: dict[str, Any], tie_mode: str) -> str:
    """``Win: agent 1 (simple) at step 69; rewards [-1, 1] (paper ties)`` for a replay record."""
    names = record.get("agents", ["agent 0", "agent 1"])
    last = record["steps"][-1] if record["steps"] else None
    step = (last["s"] if last else record["init"])["step_count"]
    res, winners = (last["result"], last.get("winners", [])) if last else ("Incomplete", [])
    rewards = last["r"] if last else [0, 0]
    if tie_mode == "paper":
        rewards = record.get("pomrl", {}).get("paper_final_reward", rewards)
    if res == "Win":
        what = f"Win: agent {winners[0]} ({names[winners[0]]}) at step {step}"
    elif res == "Tie":
        both_alive = all(a["is_alive"] for a in record["steps"][-1]["s"]["agents"])
        what = f"Tie ({'timeout' if both_alive else 'both agents died'}) at step {step}"
    else:
        what = f"Incomplete: stopped after {len(record['steps'])} steps (step {step})"
    return f"{what}; rewards {rewards} ({tie_mode} ties)"


def _header(game: int, games: int, names: tuple[str, str], seat: int | None, modes: str) -> str:
    tag = ["", ""]
    if seat is not None:
        tag[seat], tag[1 - seat] = " [agent]", " [opp]"
    return (
        f"pomrl.play  game {game + 1}/{games}  {modes}\n"
        f"agent 0 (blue): {names[0]}{tag[0]}   agent 1 (red): {names[1]}{tag[1]}\n"
    )


def make_viewer(
    header: str, show: bool, fps: float, gif: bool, cell: int, out: TextIO
) -> tuple[Callable[[np.ndarray, tuple[int, int] | None], None], list[np.ndarray]]:
    """An ``on_step(state, joint_action)`` callback that redraws the terminal (``show``) and/or collects GIF
    frames (``gif``); returns it with the frame list it fills."""
    from .sim.ascii import render
    from .sim.render import render_rgb

    frames: list[np.ndarray] = []

    def on_step(s: np.ndarray, acts: tuple[int, int] | None) -> None:
        if gif:
            frames.append(render_rgb(s, cell=cell))
        if show:
            out.write(CLEAR + header + render(s, legend=True, actions=acts) + "\n")
            out.flush()
            if fps > 0:
                time.sleep(1.0 / fps)

    return on_step, frames


def _check(cfg: Any) -> None:
    """One-line errors for bad values of the play options."""

    def _is_int(v: Any) -> bool:
        return isinstance(v, int) and not isinstance(v, bool)

    if not _is_int(cfg.games) or cfg.games < 1:
        raise ValueError(f"games: expected an integer >= 1, got {cfg.games!r}")
    if not _is_int(cfg.max_steps) or not 1 <= cfg.max_steps <= 800:
        raise ValueError(f"max_steps: expected an integer in [1, 800], got {cfg.max_steps!r}")
    if isinstance(cfg.fps, bool) or not isinstance(cfg.fps, int | float) or cfg.fps < 0:
        raise ValueError(f"fps: expected a number >= 0, got {cfg.fps!r}")
    if isinstance(cfg.gif_fps, bool) or not isinstance(cfg.gif_fps, int | float) or cfg.gif_fps <= 0:
        raise ValueError(f"gif_fps: expected a number > 0, got {cfg.gif_fps!r}")
    if not _is_int(cfg.cell) or not 8 <= cfg.cell <= 128:
        raise ValueError(f"cell: expected an integer in [8, 128], got {cfg.cell!r}")
    if str(cfg.seat) not in ("alternate", "0", "1"):
        raise ValueError(f"seat: expected alternate, 0 or 1, got {cfg.seat!r}")
    if not isinstance(cfg.ascii, bool):
        raise ValueError(f"ascii: expected true or false, got {cfg.ascii!r}")
    if cfg.replay_in is not None and cfg.replay is not None:
        raise ValueError("replay and replay_in are both set: replay_in watches a saved replay, replay saves new games")


def play(cfg: Any, out: TextIO = sys.stdout) -> list[dict[str, Any]]:
    """Play the games described by ``cfg`` (the composed play config), redraw / GIF / save them; returns the
    replay records (see :mod:`pomrl.replay`)."""
    from .replay import record_episode, save_replays
    from .sim.render import save_gif
    from .sim.rng import make_rngs

    _check(cfg)
    agent_name, opp_name = str(cfg.agent), str(cfg.opp.name)
    agent, opp = make_agent(agent_name, cfg), make_agent(opp_name, cfg)
    start_mode, tie_mode = str(cfg.env.start_mode), str(cfg.env.tie_mode)
    games, seed = int(cfg.games), int(cfg.seed)
    modes = f"seed {seed}  start {start_mode}, ties {tie_mode}"
    rngs = make_rngs(seed, 3 * games)
    records, outcomes = [], []
    for g in range(games):
        seat = g % 2 if str(cfg.seat) == "alternate" else int(cfg.seat)
        names = (agent_name, opp_name) if seat == 0 else (opp_name, agent_name)
        on_step, frames = make_viewer(
            _header(g, games, names, seat, modes), cfg.ascii, float(cfg.fps), cfg.gif is not None, cfg.cell, out
        )
        streams = (rngs[3 * g], rngs[3 * g + 1], rngs[3 * g + 2])
        init, actions, states = play_game(agent, opp, seat, streams, start_mode, int(cfg.max_steps), on_step)
        extra = {"seat": seat, "agent": agent_name, "opp": opp_name, "seed": seed, "game": g}
        extra["max_steps"] = int(cfg.max_steps)
        if agent_name == "mcts":
            extra.update(rollouts=int(cfg.demo.rollouts), depth=int(cfg.demo.depth))
        if cfg.ckpt is not None:
            extra["ckpt"] = str(cfg.ckpt)
        rec = record_episode(init, actions, states, names, start_mode, tie_mode, extra)
        records.append(rec)
        r = rec["pomrl"]["paper_final_reward"] if tie_mode == "paper" else rec["final_reward"]
        winners = rec["winners"]
        outcomes.append(1 if winners == [seat] else (-1 if winners == [1 - seat] else 0))
        line = f"game {g}: {agent_name} (agent {seat}) vs {opp_name}: {result_line(rec, tie_mode)}"
        out.write(line + f"; agent reward {r[seat]:+d}\n")
        if cfg.gif is not None:
            path = gif_path(cfg.gif, g, games)
            save_gif(frames, str(path), float(cfg.gif_fps))
            out.write(f"wrote {path} ({len(frames)} frames)\n")
        out.flush()
    if cfg.replay is not None:
        path = save_replays(cfg.replay, records)
        out.write(f"wrote {path} ({games} games; check it: python -m pomrl.sim.conformance {path})\n")
    o = np.asarray(outcomes)
    out.write(f"play: W/L/T = {(o == 1).sum()}/{(o == -1).sum()}/{(o == 0).sum()} over {games} games\n")
    out.flush()
    return records


def watch_replay(cfg: Any, out: TextIO = sys.stdout) -> list[dict[str, Any]]:
    """Redraw and/or GIF the games of the replay file ``cfg.replay_in`` (validated, re-simulated); returns the
    loaded episodes (see :func:`pomrl.replay.load_replay`)."""
    from .replay import load_replay
    from .sim.render import save_gif

    _check(cfg)
    episodes = load_replay(cfg.replay_in)
    n = len(episodes)
    for e, ep in enumerate(episodes):
        rec = ep["record"]
        pomrl = rec.get("pomrl", {})
        names = tuple(rec.get("agents", ["?", "?"]))
        tie_mode = pomrl.get("tie_mode", "reference")
        modes = f"replay {cfg.replay_in}  start {pomrl.get('start_mode', '?')}, ties {tie_mode}"
        on_step, frames = make_viewer(
            _header(e, n, names, pomrl.get("seat"), modes),
            cfg.ascii,
            float(cfg.fps),
            cfg.gif is not None,
            cfg.cell,
            out,
        )
        on_step(ep["states"][0], None)
        for t in range(len(ep["actions"])):
            on_step(ep["states"][t + 1], tuple(int(a) for a in ep["actions"][t]))
        if tie_mode == "paper" and "paper_final_reward" not in pomrl:
            tie_mode = "reference"
        out.write(f"episode {e}: {names[0]} vs {names[1]}: {result_line(rec, tie_mode)}\n")
        if cfg.gif is not None:
            path = gif_path(cfg.gif, e, n)
            save_gif(frames, str(path), float(cfg.gif_fps))
            out.write(f"wrote {path} ({len(frames)} frames)\n")
        out.flush()
    return episodes


def main() -> None:
    """Entry point: validate the group choices, then run the Hydra app."""
    import hydra

    check_choices_or_exit(sys.argv[1:], "play")

    @hydra.main(config_path=str(CONF_DIR), config_name="play", version_base="1.3")
    def app(cfg) -> None:
        try:
            check_renamed(cfg, "play")
            if cfg.replay_in is not None:
                watch_replay(cfg)
            else:
                play(cfg)
        except ValueError as e:
            fail(str(e))
        except BrokenPipeError:  # the terminal view piped into `head` and the like: stop quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            sys.exit(1)
        except OSError as e:  # an output path that cannot be written
            fail(f"{e.filename}: {e.strerror}" if e.filename else str(e))

    app()


if __name__ == "__main__":
    main()
