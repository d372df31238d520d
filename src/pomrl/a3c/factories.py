"""The default env and demonstrator factories of the workers (module-level, so spawn pickles them by name)."""

from __future__ import annotations

from typing import Any

from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.envs import EnvBase

from ..models import model_options


def needs_safe_mask(cfg: dict[str, Any]) -> bool:
    """Whether the workers' env emits ``safe_mask`` and the windows keep it: the policy filters
    (``model.action_filter: safe``) or a loss learns from it (``algo.safety_coeff``, ``safety_net_coeff`` or
    ``student_coeff`` > 0)."""
    filtered = cfg.get("model", {}).get("action_filter", "none") == "safe"
    algo = cfg.get("algo", {})
    taught = any(float(algo.get(k, 0.0) or 0.0) > 0 for k in ("safety_coeff", "safety_net_coeff", "student_coeff"))
    return filtered or taught


def make_worker_env(cfg: dict[str, Any], num_envs: int, seed: int) -> EnvBase:
    """A :class:`pomrl.envs.MiniPommermanEnv` with ``num_envs`` games against ``cfg.opp`` (env options from
    ``cfg.env``). The research options switch on the env keys they read: ``model.action_filter: safe`` ->
    ``safe_mask`` (so does ``algo.safety_coeff > 0``, :func:`needs_safe_mask`), ``demo.opponent_model: learned`` ->
    ``opponent_action``. The observation carries ``env.danger_planes`` danger planes after the 28 (the config's
    default: ``model.danger_planes``; the model's when the env config has no such key)."""
    from ..envs import make_env

    extra = {}
    if "danger_planes" not in cfg["env"]:
        extra["danger_planes"] = model_options(cfg.get("model"))["danger_planes"]
    if needs_safe_mask(cfg):
        extra["safe_mask"] = True
    if cfg.get("demo", {}).get("opponent_model", "random") == "learned":
        extra["opponent_action"] = True
    return make_env(cfg["env"], opponent=cfg["opp"]["name"], num_envs=num_envs, seed=seed, **extra)


def make_demonstrator(cfg: dict[str, Any], seed: int, model: nn.Module) -> TensorDictModuleBase:
    """The demonstrator workers' behaviour policy: a :class:`pomrl.mcts.UCTDemonstrator` with ``cfg.demo``'s
    rollouts, depth and c. With ``demo.rollout_policy: network`` (the paper's PI-A3C-NN) its rollouts are
    biased by the worker's local policy head (which follows the global weights); with ``safe_random`` the
    searcher's rollout moves are safe_random's (safe rollouts). The research options
    (``demo.trigger``, ``demo.budget``, ``demo.action_filter``, ``demo.opponent_model: learned``, ``demo.acting``,
    ``demo.planner``)
    pass through; under ``trigger: danger`` the worker's own policy (the fast acting path) acts on the quiet games,
    under ``acting: learner`` on every game (the planner's move is then the label only)."""
    from ..mcts import UCTDemonstrator

    demo = cfg["demo"]
    trigger = demo.get("trigger", "always")
    acting = demo.get("acting", "planner")
    actor = None
    if trigger == "danger" or acting == "learner":
        from ..models import ActingPolicy

        model_cfg = cfg.get("model", {})
        masked = bool(model_cfg.get("masked_actions", False))
        actor = ActingPolicy(model, masked=masked, safe=model_cfg.get("action_filter", "none") == "safe")
    rollout_policy, rollout_self = None, demo.get("rollout_policy", "random")
    if rollout_self == "network":  # the network's probabilities replace the searcher's own (random) rollout moves
        rollout_self = "random"
        from ..mcts.demonstrator import make_network_rollout_policy

        k = model_options(cfg.get("model"))["danger_planes"]
        rollout_policy = make_network_rollout_policy(model.get_policy_operator(), danger_planes=k)
    return UCTDemonstrator(
        rollouts=int(demo["rollouts"]),
        depth=int(demo["depth"]),
        c=float(demo["c"]),
        tie_mode=cfg["env"].get("tie_mode", "paper"),
        seed=seed,
        rollout_policy=rollout_policy,
        actor=actor,
        opponent=demo.get("opponent_model", "random"),
        trigger=trigger,
        budget=demo.get("budget", "fixed"),
        action_filter=demo.get("action_filter", "none"),
        adaptive_ratio=float(demo.get("adaptive_ratio", 4.0)),
        opp_model_lr=float(demo.get("opp_model_lr", 1e-2)),
        opp_model_steps=int(demo.get("opp_model_steps", 4)),
        acting=acting,
        planner=demo.get("planner", "uct"),
        rollout_self=rollout_self,
        tie_break=demo.get("tie_break", "first"),
    )
