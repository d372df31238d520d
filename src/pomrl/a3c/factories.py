"""The default env and demonstrator factories of the workers (module-level, so spawn pickles them by name)."""

from __future__ import annotations

from typing import Any

from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.envs import EnvBase


def make_worker_env(cfg: dict[str, Any], num_envs: int, seed: int) -> EnvBase:
    """A :class:`pomrl.envs.MiniPommermanEnv` with ``num_envs`` games against ``cfg.opp`` (env options from
    ``cfg.env``)."""
    from ..envs import make_env

    return make_env(cfg["env"], opponent=cfg["opp"]["name"], num_envs=num_envs, seed=seed)


def make_demonstrator(cfg: dict[str, Any], seed: int, model: nn.Module) -> TensorDictModuleBase:
    """The demonstrator workers' behaviour policy: a :class:`pomrl.mcts.UCTDemonstrator` with ``cfg.demo``'s
    rollouts, depth and c. With ``demo.rollout_policy: network`` (the paper's PI-A3C-NN) its rollouts are
    biased by the worker's local policy head (which follows the global weights)."""
    from ..mcts import UCTDemonstrator

    demo = cfg["demo"]
    rollout_policy = None
    if demo.get("rollout_policy", "random") == "network":
        from ..mcts.demonstrator import make_network_rollout_policy

        rollout_policy = make_network_rollout_policy(model.get_policy_operator())
    return UCTDemonstrator(
        rollouts=int(demo["rollouts"]),
        depth=int(demo["depth"]),
        c=float(demo["c"]),
        tie_mode=cfg["env"].get("tie_mode", "paper"),
        seed=seed,
        rollout_policy=rollout_policy,
        opponent=demo.get("opponent_model", "random"),
    )
