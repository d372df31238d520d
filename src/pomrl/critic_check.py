"""Does a trained critic know anything? ``python -m pomrl.critic_check ckpt=<run dir or .pt> [steps= games= seed=]``

Plays the checkpoint's sampled policy (its own ``model.action_filter``) against its run's opponent, in paper mode
(random corners, every tie -1), ``games`` games at a time for ``steps`` steps, and for every state of every game
that finished compares the critic's ``V(s_t)`` with the discounted return the game gave from there,
``G_t = gamma^(T - 1 - t) R`` (the run's ``algo.gamma``; ``R`` the game's +1 / -1 / tie reward). It prints one line:
the states seen, ``Var(G)``, the Monte Carlo explained variance ``1 - Var(G - V) / Var(G)``, the means of ``V`` and
``G``, the spread of ``V`` across states and the correlation of ``V`` with ``G``.

The training log's ``loss/explained_variance`` is measured against each window's bootstrapped targets, which
contain the critic's own values; this check measures it against the returns alone (docs/results.md, "A critic
of its own": a critic whose values are one constant has a spread near 0 and a correlation near 0). Games still
running after ``steps`` steps are left out, so the longest games (800-step timeouts) are under-counted.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
import torch

USAGE = __doc__.split("\n\n")[0]


def play_values(model: Any, cfg: dict, steps: int, games: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(V, G)``: the critic's value and the discounted return of every state of the games that finished within
    ``steps`` steps of ``games`` parallel games (the policy samples; ``cfg`` is the run's config, whose env the
    training workers' :func:`pomrl.a3c.factories.make_worker_env` builds, here in paper mode)."""
    from .a3c.factories import make_worker_env

    paper_mode = {"start_mode": "random_corners", "tie_mode": "paper"}
    env = make_worker_env({**cfg, "env": {**cfg.get("env", {}), **paper_mode}}, games, seed)
    gamma = float(cfg["algo"]["gamma"])
    policy, critic = model.get_policy_operator(), model.get_value_head()  # the head reads the policy's hidden
    torch.manual_seed(seed)
    open_values: list[list[float]] = [[] for _ in range(games)]
    values: list[float] = []
    returns: list[float] = []
    td = env.reset()
    with torch.no_grad():
        for _ in range(steps):
            td = policy(td)
            v = critic(td.select(*critic.in_keys)).get("state_value").reshape(-1).tolist()
            for b in range(games):
                open_values[b].append(v[b])
            out, td = env.step_and_maybe_reset(td)
            done = out.get(("next", "done")).reshape(-1)
            reward = out.get(("next", "reward")).reshape(-1)
            for b in torch.nonzero(done).reshape(-1).tolist():
                n, r = len(open_values[b]), float(reward[b])
                values += open_values[b]
                returns += [r * gamma ** (n - 1 - i) for i in range(n)]
                open_values[b] = []
    return np.asarray(values), np.asarray(returns)


def summarise(values: np.ndarray, returns: np.ndarray) -> dict[str, float]:
    """The figures of the printed line (NaN where they are undefined: no state, or returns that do not vary)."""
    from .objectives import explained_variance

    nan = float("nan")
    var_g = float(returns.var()) if returns.size else nan
    ev = explained_variance(torch.from_numpy(values), torch.from_numpy(returns))
    spread = float(values.std()) if values.size else nan
    corr = float(np.corrcoef(values, returns)[0, 1]) if values.size > 1 and spread > 0 and var_g > 0 else nan
    return {
        "states": int(values.size),
        "var_return": var_g,
        "explained_variance": ev,
        "mean_value": float(values.mean()) if values.size else nan,
        "mean_return": float(returns.mean()) if returns.size else nan,
        "value_sd": spread,
        "corr": corr,
    }


def main(argv: list[str] | None = None) -> dict[str, float]:
    from .checkpoint import KINDS, find_checkpoint, load_checkpoint, policy_from_weights
    from .plot import parse_key_values

    opts = parse_key_values(
        sys.argv[1:] if argv is None else argv,
        {"ckpt": "", "steps": "1000", "games": "32", "seed": "123"},
        "pomrl.critic_check",
        USAGE,
    )
    if not opts["ckpt"]:
        sys.exit("pomrl.critic_check: ckpt= is required (a run directory or a checkpoint file)")
    try:
        steps, games, seed = int(opts["steps"]), int(opts["games"]), int(opts["seed"])
    except ValueError:
        sys.exit(f"pomrl.critic_check: steps, games and seed must be integers, got {opts}")
    if steps < 1 or games < 1:
        sys.exit(f"pomrl.critic_check: steps and games must be >= 1, got steps={steps} games={games}")
    try:
        data = load_checkpoint(find_checkpoint(opts["ckpt"]), kinds=tuple(KINDS))
    except (FileNotFoundError, ValueError) as e:
        sys.exit(f"pomrl.critic_check: {e}")
    cfg = data["config"]
    torch.set_num_threads(1)
    model = policy_from_weights(data["model"], cfg["model"]).model  # a fresh network holding the weights, in eval
    s = summarise(*play_values(model, cfg, steps, games, seed))
    print(
        f"critic_check {opts['ckpt']}: {s['states']} states of finished games; Var(G) {s['var_return']:.4f}, "
        f"explained variance {s['explained_variance']:.3f}, mean V {s['mean_value']:+.3f} (G {s['mean_return']:+.3f}), "
        f"sd of V {s['value_sd']:.3f}, corr(V, G) {s['corr']:.3f}"
    )
    return s


if __name__ == "__main__":
    main()
