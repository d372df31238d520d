"""Evaluate an agent: ``python -m pomrl.evaluate agent=mcts opp=simple games=200 [rollouts=150 seed=0]``.

Plays ``games`` games of ``agent`` against ``opp`` (config ``pomrl/conf/evaluate.yaml`` with the groups ``env``,
``opp``, ``demo``), in the env group's mode (paper by default: random corners, every tie -1). Game ``g`` puts the agent
in seat ``g % 2``; its board comes from stream ``3g`` and seat ``k``'s agent draws from stream ``3g + 1 + k`` of
``make_rngs(seed, 3 * games)`` (the convention of :func:`pomrl.agents.match.play_games`, so built-in pairings
give the same games there and here). Prints the counts and, as its last line, exactly
``eval: W/L/T = w/l/t, mean reward R (95% CI lo..hi)``; writes ``eval.json`` into the Hydra run directory.

Matches and their summaries come from the library module :mod:`pomrl.agents.arena` (:func:`play_match`,
:func:`summarize`, :func:`last_line`), agents from the registry :mod:`pomrl.agents.registry` (:func:`make_agent`
``(name, cfg) -> Agent``, :func:`register_agent`); both re-exported here. The agents: ``mcts`` (UCT with the
``demo`` group's parameters: ``demo.rollouts``, ``demo.opponent_model``, ...), the built-in kinds of
:data:`pomrl.agents.OPPONENTS` and ``checkpoint``.
An agent that also has ``play_games(opp_name, games, seed, start_mode, tie_mode, log_every, log)`` (the
``checkpoint`` agent) plays all games against a built-in opponent at once, in lockstep (one batched network
forward per step), with the same per-game streams and so the same games as :func:`play_match`.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from .agents.arena import died_by_own_hand, killed_by, last_line, mean_ci95, play_match, summarize
from .agents.registry import AGENTS, PLUGINS, Agent, AgentFactory, BuiltinAgent, MCTSAgent, make_agent, register_agent
from .cli import check_choices_or_exit, fail
from .config import CONF_DIR, check_renamed

__all__ = ["AGENTS", "PLUGINS", "Agent", "AgentFactory", "BuiltinAgent", "MCTSAgent", "make_agent", "register_agent"]
__all__ += ["CONF_DIR", "evaluate", "play_match", "summarize", "last_line", "mean_ci95", "main"]
__all__ += ["died_by_own_hand", "killed_by"]  # the match and summary library, :mod:`pomrl.agents.arena`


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
        temp = agent.policy.temperature
        how = "sampled" + (f" at temperature {temp:g}" if temp != 1.0 else "") if agent.sample else "greedy"
        what += f" ({agent.ckpt}, {how} policy{', batched' if batched else ''})"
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
        "head": str(cfg.get("head") or "policy") if cfg.agent == "checkpoint" else None,
        # the sampled policy's temperature; none for the greedy one, which plays the argmax at any temperature
        "temperature": agent.policy.temperature if cfg.agent == "checkpoint" and agent.sample else None,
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


def main() -> None:
    """Entry point: validate the group choices, then run the Hydra app."""
    import hydra
    from hydra.core.hydra_config import HydraConfig

    check_choices_or_exit(sys.argv[1:], "evaluate")

    @hydra.main(config_path=str(CONF_DIR), config_name="evaluate", version_base="1.3")
    def app(cfg) -> None:
        try:
            check_renamed(cfg, "evaluate")
            evaluate(cfg, HydraConfig.get().runtime.output_dir)
        except ValueError as e:
            fail(str(e))

    app()


if __name__ == "__main__":
    main()
