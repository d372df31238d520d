"""Evaluate an agent: ``python -m pomrl.evaluate agent=mcts opp=simple games=200 [rollouts=150 seed=0]``.

Plays ``games`` games of ``agent`` against ``opp`` (config ``pomrl/conf/evaluate.yaml`` with the groups ``env``,
``opp``, ``demo``), in the env group's mode (paper by default: random corners, every tie -1). Game ``g`` puts the agent
in seat ``g % 2``; its board comes from stream ``3g`` and seat ``k``'s agent draws from stream ``3g + 1 + k`` of
``make_rngs(seed, 3 * games)`` (the convention of :func:`pomrl.agents.match.play_games`, so built-in pairings
give the same games there and here). Prints the counts and, as its last line, exactly
``eval: W/L/T = w/l/t, mean reward R (95% CI lo..hi)``; writes ``eval.json`` into the Hydra run directory.

Agents come from the registry :mod:`pomrl.agents.registry` (:func:`make_agent` ``(name, cfg) -> Agent``,
:func:`register_agent`; re-exported here): ``mcts`` (UCT with the ``demo`` group's parameters: ``demo.rollouts``,
``demo.opponent_model``, ...), the built-in kinds of :data:`pomrl.agents.OPPONENTS` and ``checkpoint``.
An agent that also has ``play_games(opp_name, games, seed, start_mode, tie_mode, log_every, log)`` (the
``checkpoint`` agent) plays all games against a built-in opponent at once, in lockstep (one batched network
forward per step), with the same per-game streams and so the same games as :func:`play_match`.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .agents.registry import AGENTS, PLUGINS, Agent, AgentFactory, BuiltinAgent, MCTSAgent, make_agent, register_agent
from .config import CONF_DIR, ConfigError, check_group_choices, check_renamed

__all__ = ["AGENTS", "PLUGINS", "Agent", "AgentFactory", "BuiltinAgent", "MCTSAgent", "make_agent", "register_agent"]
__all__ += ["CONF_DIR", "evaluate", "play_match", "summarize", "last_line", "mean_ci95", "main"]


def new_match_result(games: int) -> dict[str, np.ndarray]:
    """The per-game arrays of a :func:`play_match` result, zeroed (seats ``g % 2``)."""
    return {
        "outcome": np.zeros(games, dtype=np.int8),
        "timeout": np.zeros(games, dtype=np.bool_),
        "length": np.zeros(games, dtype=np.int64),
        "reward": np.zeros(games, dtype=np.float32),
        "seat": (np.arange(games) % 2).astype(np.int64),
        "agent_suicide": np.zeros(games, dtype=np.bool_),
        "opp_suicide": np.zeros(games, dtype=np.bool_),
        "agent_kill": np.zeros(games, dtype=np.bool_),
    }


def record_game_end(
    out: dict[str, np.ndarray], g: int, s: np.ndarray, prev: np.ndarray, a0: int, a1: int, seat: int, tie_mode: int
) -> None:
    """Write game ``g``'s entries of ``out`` from its final state ``s``, the state ``prev`` before the last step
    and that step's actions ``a0, a1``; the agent played ``seat``, ``tie_mode`` is the mode's id."""
    from .sim.constants import A_ALIVE, AGENT_FIELDS, OFF_AGENTS, OFF_STEP
    from .sim.core import reward

    me = s[OFF_AGENTS + seat * AGENT_FIELDS + A_ALIVE] != 0
    other = s[OFF_AGENTS + (1 - seat) * AGENT_FIELDS + A_ALIVE] != 0
    out["outcome"][g] = 1 if me and not other else (-1 if other and not me else 0)
    out["timeout"][g] = me and other
    out["length"][g] = s[OFF_STEP]
    out["reward"][g] = reward(s, seat, tie_mode)
    if not me:
        out["agent_suicide"][g] = died_by_own_hand(prev, a0, a1, seat)
    if not other:
        out["opp_suicide"][g] = died_by_own_hand(prev, a0, a1, 1 - seat)
        out["agent_kill"][g] = killed_by(prev, a0, a1, seat)


def play_match(
    agent: Agent,
    opp: Agent,
    games: int,
    seed: int,
    start_mode: str,
    tie_mode: str,
    log_every: int = 0,
    log: Callable[[str], None] | None = None,
) -> dict[str, np.ndarray]:
    """Play the games (see the module docstring). Returns arrays of length ``games`` from the agent's side:
    ``outcome`` (1 win, -1 loss, 0 tie), ``timeout`` (tie at step 800, both alive), ``length``, ``reward``
    (final reward under ``tie_mode``), ``seat``, ``agent_suicide`` / ``opp_suicide`` (that player died by its own
    hand, see :func:`died_by_own_hand`), ``agent_kill`` (the opponent died by the agent's bombs, see
    :func:`killed_by`); plus ``agent_time_s`` / ``agent_moves`` (float / int totals)."""
    from .sim.constants import A_ALIVE, AGENT_FIELDS, OFF_AGENTS, start_mode_id, tie_mode_id
    from .sim.core import is_done, new_state, new_workspace, step_ws
    from .sim.generate import reset
    from .sim.rng import make_rngs

    sm, tm = start_mode_id(start_mode), tie_mode_id(tie_mode)
    if int(games) < 1:
        raise ValueError(f"games: expected an integer >= 1, got {games!r}")
    rngs = make_rngs(seed, 3 * games)
    s, ws = new_state(), new_workspace()
    out = new_match_result(games)
    prev = new_state()
    agent_time, agent_moves = 0.0, 0
    for g in range(games):
        seat = g % 2
        reset(s, rngs[3 * g], sm)
        agent.reset(seat, rngs[3 * g + 1 + seat])
        opp.reset(1 - seat, rngs[3 * g + 2 - seat])
        players = (agent, opp) if seat == 0 else (opp, agent)
        while not is_done(s):
            acts = [0, 0]
            for p in (0, 1):
                if s[OFF_AGENTS + p * AGENT_FIELDS + A_ALIVE] != 0:
                    if p == seat:
                        t0 = time.perf_counter()
                        acts[p] = players[p].act(s)
                        agent_time += time.perf_counter() - t0
                        agent_moves += 1
                    else:
                        acts[p] = players[p].act(s)
            prev[:] = s
            step_ws(s, acts[0], acts[1], ws)
        record_game_end(out, g, s, prev, acts[0], acts[1], seat, tm)
        if log is not None and log_every and (g + 1) % log_every == 0:
            log(progress_line(out, g + 1, games, agent_time, agent_moves))
    out["agent_time_s"] = np.float64(agent_time)
    out["agent_moves"] = np.int64(agent_moves)
    return out


def progress_line(out: dict[str, np.ndarray], done: int, games: int, agent_time: float, agent_moves: int) -> str:
    """``[done/games] W/L/T = ..., mean reward ..., ms/move`` over the games finished so far (``out["length"] >
    0`` marks them: every game lasts at least one step)."""
    fin = out["length"] > 0
    o = out["outcome"][fin]
    return (
        f"[{done}/{games}] W/L/T = {(o == 1).sum()}/{(o == -1).sum()}/{(o == 0).sum()}, "
        f"mean reward {out['reward'][fin].mean():.3f}, {agent_time / max(agent_moves, 1) * 1e3:.2f} ms/move"
    )


def died_by_own_hand(prev: np.ndarray, a0: int, a1: int, seat: int) -> bool:
    """Would ``seat`` also die in the step ``prev -> (a0, a1)`` if the other player's bombs were not there?
    True: it was killed by its own bombs or walked into standing flames (a suicide). The env's rule
    (:func:`pomrl.envs.games.is_suicide`), so evaluation and training count suicides alike."""
    from .envs.games import is_suicide
    from .sim.core import new_state, new_workspace

    prev = np.ascontiguousarray(prev, dtype=np.int16)
    return bool(is_suicide(prev, int(a0), int(a1), int(seat), new_state(), new_workspace()))


def killed_by(prev: np.ndarray, a0: int, a1: int, seat: int) -> bool:
    """The other player died in the step ``prev -> (a0, a1)``: would it have survived without ``seat``'s bombs?
    (a kill by ``seat``). The env's rule (:func:`pomrl.envs.games.is_kill`, the mirror of the suicide rule)."""
    from .envs.games import is_kill
    from .sim.core import new_state, new_workspace

    prev = np.ascontiguousarray(prev, dtype=np.int16)
    return bool(is_kill(prev, int(a0), int(a1), int(seat), new_state(), new_workspace()))


def mean_ci95(x: np.ndarray) -> tuple[float, float, float]:
    """Mean and its normal-approximation 95% interval (mean +- 1.96 * sample std / sqrt(n))."""
    x = np.asarray(x, dtype=np.float64)
    m = float(x.mean())
    if x.size < 2:
        return m, m, m
    h = 1.96 * float(x.std(ddof=1)) / math.sqrt(x.size)
    return m, m - h, m + h


def summarize(res: dict[str, np.ndarray]) -> dict[str, Any]:
    """Counts (wins, losses, ties split into double deaths and timeouts, per seat; the agent's suicides and
    kills, also in double deaths), mean reward and its CI, mean length."""
    o, t, seat = res["outcome"], res["timeout"], res["seat"]
    m, lo, hi = mean_ci95(res["reward"])
    by_seat = {}
    for k in (0, 1):
        ok = o[seat == k]
        by_seat[str(k)] = {"games": int(ok.size), "W": int((ok == 1).sum()), "L": int((ok == -1).sum())}
        by_seat[str(k)]["T"] = int((ok == 0).sum())
    moves = int(res["agent_moves"])
    return {
        "games": int(o.size),
        "W": int((o == 1).sum()),
        "L": int((o == -1).sum()),
        "T": int((o == 0).sum()),
        "tie_double_death": int(((o == 0) & ~t).sum()),
        "tie_timeout": int(((o == 0) & t).sum()),
        "L_by_suicide": int(((o == -1) & res["agent_suicide"]).sum()),
        "W_by_opp_suicide": int(((o == 1) & res["opp_suicide"]).sum()),
        "suicides": int(res["agent_suicide"].sum()),
        "kills": int(res["agent_kill"].sum()),
        "W_by_kill": int(((o == 1) & res["agent_kill"]).sum()),
        "mean_reward": m,
        "ci95": [lo, hi],
        "mean_length": float(res["length"].mean()),
        "by_seat": by_seat,
        "agent_ms_per_move": float(res["agent_time_s"]) / max(moves, 1) * 1e3,
        "agent_moves": moves,
    }


def last_line(summary: dict[str, Any], prefix: str = "eval") -> str:
    """The contract's final line: ``eval: W/L/T = w/l/t, mean reward R (95% CI lo..hi)`` (another ``prefix``,
    e.g. ``eval (sample)``, for the lines before it)."""
    lo, hi = summary["ci95"]
    return (
        f"{prefix}: W/L/T = {summary['W']}/{summary['L']}/{summary['T']}, "
        f"mean reward {summary['mean_reward']:.3f} (95% CI {lo:.3f}..{hi:.3f})"
    )


def _warm_up(agent: Agent, opp: Agent, start_mode: str) -> None:
    """One throw-away move of each agent (compiles / loads the numba code outside the timed games)."""
    from .sim.constants import start_mode_id
    from .sim.core import new_state
    from .sim.generate import reset
    from .sim.rng import make_rng

    s = new_state()
    reset(s, make_rng(0), start_mode_id(start_mode))
    for seat, a in enumerate((agent, opp)):
        a.reset(seat, make_rng(1))
        a.act(s)


def evaluate(cfg: Any, output_dir: str | Path) -> dict[str, Any]:
    """Run the evaluation described by ``cfg`` (the composed evaluate config), print the report, write
    ``output_dir/eval.json`` and return its content."""
    from omegaconf import OmegaConf

    games = cfg.games
    if isinstance(games, bool) or not isinstance(games, int) or games < 1:
        raise ValueError(f"games: expected an integer >= 1, got {games!r}")
    agent = make_agent(str(cfg.agent), cfg)
    opp = make_agent(str(cfg.opp.name), cfg)
    mode = f"start {cfg.env.start_mode}, ties {cfg.env.tie_mode}"
    what = str(cfg.agent)
    if cfg.agent == "mcts":
        what += f" ({cfg.demo.rollouts} rollouts, depth {cfg.demo.depth}, opponent model {agent.search.opponent}"
        what += (
            f"/{agent.search.rollout_opponent} in rollouts)"
            if agent.search.rollout_opponent != agent.search.opponent
            else ")"
        )
    batched = hasattr(agent, "play_games") and isinstance(opp, BuiltinAgent)
    if cfg.agent == "checkpoint":
        what += f" ({agent.ckpt}, {'sampled' if agent.sample else 'greedy'} policy{', batched' if batched else ''})"
    print(f"evaluate: {what} vs {cfg.opp.name}, {games} games, seed {cfg.seed}, {mode}", flush=True)
    _warm_up(agent, opp, str(cfg.env.start_mode))
    t0 = time.perf_counter()
    args = (games, int(cfg.seed), str(cfg.env.start_mode), str(cfg.env.tie_mode), int(cfg.get("log_every", 0) or 0))
    log = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    if batched:  # all games in lockstep, one forward per step (same games as play_match)
        res = agent.play_games(opp.name, *args, log)
    else:
        res = play_match(agent, opp, *args, log)
    wall = time.perf_counter() - t0
    summ = summarize(res)
    report = {
        "agent": str(cfg.agent),
        "opp": str(cfg.opp.name),
        "games": games,
        "seed": int(cfg.seed),
        "start_mode": str(cfg.env.start_mode),
        "tie_mode": str(cfg.env.tie_mode),
        "rollouts": int(cfg.demo.rollouts) if cfg.agent == "mcts" else None,
        "opponent_model": agent.search.opponent if cfg.agent == "mcts" else None,
        "rollout_opponent_model": agent.search.rollout_opponent if cfg.agent == "mcts" else None,
        "ckpt": str(agent.ckpt) if cfg.agent == "checkpoint" else None,
        "policy_mode": ("sample" if agent.sample else "greedy") if cfg.agent == "checkpoint" else None,
        "action_filter": ("safe" if agent.policy.safe else "none") if cfg.agent == "checkpoint" else None,
        "summary": summ,
        "wall_s": wall,
        "per_game": {
            k: res[k].tolist()
            for k in ("outcome", "timeout", "length", "reward", "seat", "agent_suicide", "opp_suicide", "agent_kill")
        },
        "config": OmegaConf.to_container(cfg, resolve=True),
        "command": " ".join(["python -m pomrl.evaluate"] + sys.argv[1:]),
    }
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "eval.json", "w") as f:
        json.dump(report, f, indent=1)
    s = summ
    print(
        f"losses by suicide: {s['L_by_suicide']}/{s['L']}; wins by the opponent's suicide: "
        f"{s['W_by_opp_suicide']}/{s['W']}, by a kill: {s['W_by_kill']}/{s['W']}; "
        f"ties: {s['tie_double_death']} double deaths, {s['tie_timeout']} timeouts; "
        f"seat 0 W/L/T {s['by_seat']['0']['W']}/{s['by_seat']['0']['L']}/{s['by_seat']['0']['T']}, "
        f"seat 1 W/L/T {s['by_seat']['1']['W']}/{s['by_seat']['1']['L']}/{s['by_seat']['1']['T']}; "
        f"mean length {s['mean_length']:.1f}; {s['agent_ms_per_move']:.3f} ms per agent move; {wall:.1f} s"
    )
    print(f"wrote {out / 'eval.json'}")
    print(last_line(summ), flush=True)
    return report


def _fail(msg: str) -> None:
    print(f"error: {msg}", file=sys.stderr, flush=True)
    sys.exit(2)


def _check_group_choices(argv: list[str], config_name: str = "evaluate") -> None:
    """One-line errors for unknown config group options and renamed keys (:func:`pomrl.config.check_group_choices`;
    Hydra's own message spans several lines)."""
    try:
        check_group_choices(argv, config_name)
    except ConfigError as e:
        _fail(str(e))


def main() -> None:
    """Entry point: validate the group choices, then run the Hydra app."""
    import hydra
    from hydra.core.hydra_config import HydraConfig

    _check_group_choices(sys.argv[1:])

    @hydra.main(config_path=str(CONF_DIR), config_name="evaluate", version_base="1.3")
    def app(cfg) -> None:
        try:
            check_renamed(cfg, "evaluate")
            evaluate(cfg, HydraConfig.get().runtime.output_dir)
        except ValueError as e:
            _fail(str(e))

    app()


if __name__ == "__main__":
    main()
