"""The A3C / PI-A3C objective of one worker update, from torchrl parts.

``L = lambda_pi L_pi + lambda_v L_v - lambda_H H  (+ lambda_PI L_PI on demonstrator workers)``: the first three
terms are torchrl's ``A2CLoss`` (``loss_objective``, ``loss_critic`` with the ``l2`` distance, ``loss_entropy``),
the advantages and value targets are torchrl's ``TD1Estimator`` (the bootstrapped n-step return inside each t_max
window: the first step of a window gets a t_max-step return, the last a 1-step return, and a termination inside
the window cuts the sum), and the imitation term is :class:`PlannerImitationLoss`.

The shared trunk runs **once** per update: :func:`a3c_loss` writes ``hidden`` (with its graph) into the batch,
and the losses are built on the heads that read ``hidden``; with ``algo.reuse_acting_graph`` a model-free worker
passes the acting pass's ``hidden`` (its graph kept) and the loss runs no trunk pass of its own. ``A2CLoss`` on
the full actor and critic would run the trunk twice for the loss and twice more for the estimator
(``tests/train/test_losses.py`` checks that both give the same gradients). With ``model.critic: separate`` the value
head reads ``observation`` through a trunk of its own (:func:`state_values`), so the critic's loss and the
policy's terms share no parameters. The values at ``t+1`` come from the
same forward pass (the window's next step), so only the window's last next-observation (and next-observations of
truncated steps, whose next state is not the following row) cost an extra no-grad trunk pass.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.modules import ActorValueOperator
from torchrl.objectives import A2CLoss
from torchrl.objectives.value import TD1Estimator

from ..models.actor_critic import learned_safe_mask
from .imitation import PlannerImitationLoss, check_imitation_target

#: the loss options (pomrl/conf/algo/pi_a3c.yaml) and the paper's values
LOSS_DEFAULTS = {
    "gamma": 0.999,
    "value_coeff": 0.5,
    "policy_coeff": 1.0,
    "entropy_coeff": 0.01,
    "imitation_coeff": 1.0,
    "critic_loss": "l2",
    "a3c_loss_on_demo": True,
    "imitation_target": "action",
    "imitation_temperature": 1.0,
    "safety_coeff": 0.0,
    "safety_margin": 0.0,
    "safety_detach_safe": False,
    "safety_net_coeff": 0.0,
    "safety_net_unsafe_weight": 5.0,
    "student_coeff": 0.0,
    "student_margin": 10.0,
}


@dataclass
class A3CLosses:
    """The pieces of one worker's objective (built by :func:`make_a3c_losses`)."""

    trunk: TensorDictModule
    value_head: TensorDictModule
    a2c: A2CLoss
    estimator: TD1Estimator
    imitation: PlannerImitationLoss
    policy_coeff: float
    a3c_loss_on_demo: bool
    replay: PlannerImitationLoss | None = None  # the demonstration-replay term, on the full policy operator
    safety_coeff: float = 0.0  # weight of the safe-action distillation term (:func:`safety_loss`); 0 = off
    safety_margin: float = 0.0  # > 0: that term is the hinge of :func:`unsafe_hinge` with this margin
    safety_detach_safe: bool = False  # the hinge lowers unsafe logits only (the safe log-sum-exp detached)
    safety_net: TensorDictModule | None = None  # the model's SafetyNet (model.safety_net), trained by BCE
    safety_net_coeff: float = 0.0  # weight of its loss (:func:`safety_net_loss`); 0 = off
    safety_net_unsafe_weight: float = 5.0  # weight of an unsafe (row, action) in the BCE: unsafe actions are rare
    safety_threshold: float = 0.5  # P(safe) at which the learned filter allows an action (its logged error rates)
    student_head: TensorDictModule | None = None  # the model's student head (model.student_head)
    student_coeff: float = 0.0  # weight of its term (:func:`student_loss`); 0 = off
    student_margin: float = 10.0  # the margin of that term's hinge on the filter's unsafe actions


def loss_options(cfg: Mapping[str, Any] | None) -> dict[str, Any]:
    """The loss options of ``cfg`` (an algo config mapping; unknown keys are ignored), validated."""
    opts = {k: (cfg or {}).get(k, v) for k, v in LOSS_DEFAULTS.items()}
    if not 0.0 <= float(opts["gamma"]) <= 1.0:
        raise ValueError(f"algo.gamma must be in [0, 1], got {opts['gamma']}")
    for key in (
        "value_coeff",
        "policy_coeff",
        "entropy_coeff",
        "imitation_coeff",
        "safety_coeff",
        "safety_margin",
        "safety_net_coeff",
        "safety_net_unsafe_weight",
        "student_coeff",
        "student_margin",
    ):
        if float(opts[key]) < 0:
            raise ValueError(f"algo.{key} must be >= 0, got {opts[key]}")
    if not isinstance(opts["safety_detach_safe"], bool):
        raise ValueError(f"algo.safety_detach_safe must be true | false, got {opts['safety_detach_safe']!r}")
    if opts["safety_detach_safe"] and float(opts["safety_margin"]) == 0:
        raise ValueError("algo.safety_detach_safe=true shapes the hinge: it needs algo.safety_margin > 0")
    if float(opts["safety_margin"]) > 0 and float(opts["safety_coeff"]) == 0:
        raise ValueError("algo.safety_margin > 0 needs algo.safety_coeff > 0 (the margin shapes that term)")
    if opts["critic_loss"] not in ("l2", "l1", "smooth_l1"):
        raise ValueError(f"algo.critic_loss must be l2 | l1 | smooth_l1, got {opts['critic_loss']!r}")
    check_imitation_target(opts["imitation_target"], opts["imitation_temperature"], "algo.")
    return opts


def make_a3c_losses(
    model: ActorValueOperator, cfg: Mapping[str, Any] | None = None, imitation_mask: str | None = None
) -> A3CLosses:
    """Build the A3C + planner-imitation losses on ``model`` (from :func:`pomrl.models.make_actor_critic`).

    ``cfg`` holds the loss options (gamma, value_coeff, policy_coeff, entropy_coeff, imitation_coeff,
    critic_loss, a3c_loss_on_demo, imitation_target, imitation_temperature); missing ones take the paper's
    values. The imitation target also applies to the demonstration-replay term (``replay``, on the policy
    operator: replayed pairs carry observations, not the trunk's ``hidden``). ``imitation_mask``: the boolean key
    marking the rows that carry a demonstration (``planner_step`` under ``demo.trigger: danger``; None: every row).
    """
    opts = loss_options(cfg)
    safety_net = getattr(model, "safety_net", None)
    if float(opts["safety_net_coeff"]) > 0 and safety_net is None:
        raise ValueError("algo.safety_net_coeff > 0 needs a model with model.safety_net=true")
    student_head = getattr(model, "student_head", None)
    if float(opts["student_coeff"]) > 0 and student_head is None:
        raise ValueError("algo.student_coeff > 0 needs a model with model.student_head=true")
    policy_head, value_head = model.get_policy_head(), model.get_value_head()
    a2c = A2CLoss(
        policy_head,
        value_head,
        entropy_coeff=float(opts["entropy_coeff"]),
        critic_coeff=float(opts["value_coeff"]),
        loss_critic_type=opts["critic_loss"],
    )
    estimator = TD1Estimator(gamma=float(opts["gamma"]), value_network=None)
    target = {"target": opts["imitation_target"], "temperature": float(opts["imitation_temperature"])}
    imitation = PlannerImitationLoss(policy_head, coeff=float(opts["imitation_coeff"]), **target)
    if imitation_mask is not None:
        imitation.set_keys(mask=imitation_mask)
    replay = PlannerImitationLoss(model.get_policy_operator(), **target)
    return A3CLosses(
        trunk=model.module[0],
        value_head=value_head,
        a2c=a2c,
        estimator=estimator,
        imitation=imitation,
        policy_coeff=float(opts["policy_coeff"]),
        a3c_loss_on_demo=bool(opts["a3c_loss_on_demo"]),
        replay=replay,
        safety_coeff=float(opts["safety_coeff"]),
        safety_margin=float(opts["safety_margin"]),
        safety_detach_safe=bool(opts["safety_detach_safe"]),
        safety_net=safety_net,
        safety_net_coeff=float(opts["safety_net_coeff"]),
        student_head=student_head,
        student_coeff=float(opts["student_coeff"]),
        student_margin=float(opts["student_margin"]),
        safety_net_unsafe_weight=float(opts["safety_net_unsafe_weight"]),
        safety_threshold=float(getattr(safety_net, "threshold", 0.5)),
    )


def next_state_values(losses: A3CLosses, batch: TensorDictBase, values: torch.Tensor) -> torch.Tensor:
    """``V(s_{t+1})`` for every step of a ``[B, T]`` window, detached.

    ``values`` are ``V(s_t)`` ``[B, T, 1]``. Inside the window ``V(s_{t+1})`` is the next row's value unless the
    episode ended at ``t``; the window's last step and truncated steps (done, not terminated) are evaluated on
    their ``("next", "observation")``; terminated steps get 0 (the estimator ignores them anyway).
    """
    done = batch.get(("next", "done"))
    terminated = batch.get(("next", "terminated"))
    next_values = torch.zeros_like(values)
    next_values[:, :-1] = values[:, 1:]
    need = done & ~terminated
    need[:, -1] = ~terminated[:, -1]
    next_values = torch.where(done & terminated, torch.zeros_like(next_values), next_values)
    rows = need.squeeze(-1)
    if rows.any():
        with torch.no_grad():
            next_values[rows] = state_values(losses, batch.get("next")[rows])
    return next_values.detach()


def state_values(losses: A3CLosses, td: TensorDictBase) -> torch.Tensor:
    """The critic's ``V(s)`` on ``td`` (``[..., 1]``), from its ``hidden`` where the value head reads the shared
    trunk's output (the trunk runs first if ``td`` has none), from its ``observation`` where the critic has a
    trunk of its own (``model.critic: separate``)."""
    keys = list(losses.value_head.in_keys)
    if "hidden" in keys and "hidden" not in td.keys():
        td = losses.trunk(td.select(*losses.trunk.in_keys).copy())
    return losses.value_head(td.select(*keys).copy()).get("state_value")


def explained_variance(values: torch.Tensor, targets: torch.Tensor) -> float:
    """The critic's explained variance ``1 - Var(targets - values) / Var(targets)`` over all elements (population
    variances): 1 = the values predict the targets exactly, 0 = no better than their mean, < 0 worse. NaN when
    the targets do not vary (``Var(targets) == 0``, e.g. a one-step window), never a division error."""
    targets, values = targets.detach().reshape(-1).double(), values.detach().reshape(-1).double()
    var = targets.var(unbiased=False) if targets.numel() else torch.zeros((), dtype=torch.float64)
    if not torch.isfinite(var) or var.item() <= 0.0:
        return float("nan")
    return float(1.0 - (targets - values).var(unbiased=False) / var)


def acting_probs(losses: A3CLosses, batch: TensorDictBase) -> torch.Tensor:
    """The acting policy's distribution (``[..., actions]``, its filter applied) on the window's states, from the
    trunk's ``hidden`` of the loss pass, without gradient."""
    actor = losses.imitation.actor_network
    with torch.no_grad():
        return actor.get_dist(batch.select(*actor.in_keys)).probs


def policy_bomb_prob(losses: A3CLosses, batch: TensorDictBase) -> float:
    """The policy's mean probability of Bomb (action 5) on the window's states (:func:`acting_probs`; logged as
    ``demo/policy_bomb_prob``)."""
    return acting_probs(losses, batch)[..., 5].mean().item()


def unsafe_hinge(logits: torch.Tensor, safe: torch.Tensor, margin: float, detach_safe: bool = False) -> torch.Tensor:
    """The mean over the states of ``sum_{a unsafe} relu(z_a - logsumexp_{a' safe} z_a' + margin)``: zero once every
    unsafe logit ``z_a`` sits ``margin`` below the log-sum-exp of the safe ones (an unsafe action then has at most
    ``exp(-margin)`` times the safe actions' probability), and until then a gradient of constant size on each
    offending logit, however small its probability already is. ``safe`` (bool, the shape of ``logits``) must
    mark at least one action per state (the safe-action filter never masks every action). ``detach_safe``: the
    safe actions' log-sum-exp is a constant of the gradient, so the hinge only lowers unsafe logits and never
    raises (sharpens) the safe ones (``algo.safety_detach_safe``)."""
    safe_lse = torch.logsumexp(logits.masked_fill(~safe, float("-inf")), -1, keepdim=True)
    if detach_safe:
        safe_lse = safe_lse.detach()
    return (torch.relu(logits - safe_lse + margin) * (~safe)).sum(-1).mean()


def distill_loss(logits: torch.Tensor, target: torch.Tensor, safe: torch.Tensor, margin: float):
    """``(loss, ce, hinge, unsafe_mass)``: the cross-entropy of the student's ``logits`` to the teacher's
    restricted policy ``target`` plus the hinge ``sum_{a unsafe} relu(z_a - logsumexp_{safe}(z) + margin)``, both
    means over the states; ``unsafe_mass`` is the student's mean probability of the unsafe actions (detached)."""
    logp = torch.log_softmax(logits, -1)
    ce = -(target * logp.clamp_min(-1e4)).sum(-1).mean()
    hinge = unsafe_hinge(logits, safe, margin)
    loss = ce + hinge if margin > 0 else ce
    with torch.no_grad():
        unsafe_mass = (logp.exp() * (~safe)).sum(-1).mean()
    return loss, ce.detach(), hinge.detach(), unsafe_mass


def safety_loss(losses: A3CLosses, batch: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
    """The safe-action distillation term (``algo.safety_coeff``): ``-mean log sum_{a safe} pi_raw(a | s)``, where
    ``pi_raw`` is the softmax of the policy head's **unmasked** logits and "safe" is the env's ``safe_mask`` (the
    actions :func:`pomrl.agents.safe_random.safe_action_mask` does not prove fatal); with ``algo.safety_margin > 0``
    it is the hinge :func:`unsafe_hinge` with that margin instead (the distillation's, :mod:`pomrl.distill`: the
    log term's gradient vanishes with the unsafe mass, the hinge's does not). It teaches the network itself
    to put no mass on the actions the filter would mask, so the policy can act without the filter after training
    (``eval_action_filter: none``). Returns the unweighted term and the mean unsafe mass (detached). Reads the
    trunk's ``hidden`` of the loss pass; the filter's masked distribution gives these logits no other gradient."""
    head = losses.imitation.actor_network.module[0]  # the logits module of the policy head (reads hidden)
    logits = head(batch.select(*head.in_keys)).get("logits")
    logp = torch.log_softmax(logits, dim=-1)
    safe = batch.get("safe_mask")
    safe_logmass = torch.logsumexp(logp.masked_fill(~safe, float("-inf")), dim=-1)
    unsafe_mass = (1.0 - safe_logmass.exp()).mean().detach()
    if losses.safety_margin > 0:
        return unsafe_hinge(logits, safe, losses.safety_margin, losses.safety_detach_safe), unsafe_mass
    return -safe_logmass.mean(), unsafe_mass


def student_loss(losses: A3CLosses, batch: TensorDictBase) -> tuple[torch.Tensor, dict[str, float]]:
    """The student head's term (``algo.student_coeff``, ``model.student_head``): online distillation of the policy
    that acts (with the safe-action filter) into a head that must act without it. The cross-entropy of the
    student's softmax to the acting policy's distribution (the filtered one, detached: the teacher gets no
    gradient from it) plus :func:`unsafe_hinge` (margin ``algo.student_margin``; 0 = the cross-entropy alone) on
    the env's ``safe_mask``, mean over the window's states: :func:`distill_loss`, :mod:`pomrl.distill`'s
    objective, on the teacher's own states while it learns.
    Reads the trunk's ``hidden`` with its graph, so the trunk learns the features the student needs (with
    ``model.student_trunk: separate`` the student's own trunk reads ``observation`` instead). Returns the
    unweighted term and the logs ``student_ce``, ``student_hinge``, ``student_unsafe_mass`` (the student's mean
    probability of unsafe actions) and ``student_agreement`` (its argmax equals the teacher's)."""
    target = acting_probs(losses, batch)
    logits = losses.student_head(batch.select(*losses.student_head.in_keys)).get("student_logits")
    loss, ce, hinge, unsafe = distill_loss(logits, target, batch.get("safe_mask"), losses.student_margin)
    agree = (logits.argmax(-1) == target.argmax(-1)).float().mean()
    logs = {
        "student_ce": ce.item(),
        "student_hinge": hinge.item(),
        "student_unsafe_mass": unsafe.item(),
        "student_agreement": agree.item(),
    }
    return loss, logs


def safety_net_loss(losses: A3CLosses, batch: TensorDictBase) -> tuple[torch.Tensor, dict[str, float]]:
    """The :class:`pomrl.models.actor_critic.SafetyNet`'s loss (``algo.safety_net_coeff``): binary cross-entropy
    of its ``safety_logits`` against the env's ``safe_mask``, mean over the window's states and the 6 actions, an
    unsafe (state, action) weighted ``algo.safety_net_unsafe_weight`` (the rare class; the term is returned before
    ``algo.safety_net_coeff``). Its parameters are its own, so the term changes nothing else. Logs ``safety_net_bce``,
    ``safety_net_miss`` (the share of unsafe actions it calls safe at ``safety_threshold``: the error that kills a
    learned-filter agent) and ``safety_net_block`` (the share of safe actions it calls unsafe)."""
    logits = losses.safety_net(batch.select(*losses.safety_net.in_keys)).get("safety_logits")
    safe = batch.get("safe_mask")
    weight = torch.where(safe, 1.0, losses.safety_net_unsafe_weight).to(logits.dtype)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(logits, safe.to(logits.dtype), weight=weight)
    with torch.no_grad():
        called_safe = learned_safe_mask(logits, losses.safety_threshold)  # the learned filter's own rule
        unsafe = ~safe
        miss = (called_safe & unsafe).sum() / unsafe.sum().clamp_min(1)
        block = (~called_safe & safe).sum() / safe.sum().clamp_min(1)
    return bce, {"safety_net_bce": bce.item(), "safety_net_miss": miss.item(), "safety_net_block": block.item()}


def a3c_loss(
    losses: A3CLosses,
    batch: TensorDictBase,
    *,
    is_demo: bool,
    replay: TensorDictBase | None = None,
    replay_weight: float = 1.0,
    hidden: torch.Tensor | None = None,
    critic_only: bool = False,
    safety: bool = True,
) -> tuple[torch.Tensor, dict[str, float]]:
    """The total loss of one update on a ``[B, T]`` window (time last) and its logged parts.

    Non-demonstrator workers: the A3C terms. Demonstrator workers (``is_demo``): the imitation term on
    ``expert_action``, plus the A3C terms when ``a3c_loss_on_demo`` (paper: yes). Any worker given a ``replay``
    minibatch (``algo.demo_replay``: pairs from the shared demonstration buffer) adds ``replay_weight`` times the
    imitation loss on it. With ``algo.safety_coeff > 0`` every worker adds the safe-action distillation term
    (:func:`safety_loss`, on the batch's ``safe_mask``); with ``algo.safety_net_coeff > 0`` the model's
    ``safety_net`` learns that mask (:func:`safety_net_loss`). Returns ``(loss, logs)`` where ``logs`` maps
    ``objective``, ``critic``, ``entropy_bonus`` (the weighted loss terms), ``entropy``, ``explained_variance`` (the
    critic's, :func:`explained_variance` of the values against the value targets; left out when the targets do
    not vary), on demonstrators ``imitation``,
    ``imitation_agreement`` (and ``imitation_target_entropy`` with a soft target), and with a replay minibatch
    ``replay_loss`` (the weighted term) and ``replay_agreement``, with the safety term ``safety`` (weighted) and
    ``unsafe_mass`` (the unmasked policy's mean probability of unsafe actions), and with ``algo.safety_net_coeff``
    the :func:`safety_net_loss` figures, with ``algo.student_coeff`` the :func:`student_loss` figures, to floats.

    ``hidden`` (``algo.reuse_acting_graph``): the trunk's output on the window's observations ``[B, T, hidden]``,
    with its graph (the acting pass's, :meth:`pomrl.models.ActingPolicy.take_hidden`); the loss then reads it
    instead of running the trunk on the window (None: the loss runs the trunk).

    ``critic_only`` (``algo.critic_warmup_frames``): the loss is the critic's term alone, on a detached ``hidden``,
    so only the value head gets gradients (the trunk and the policy head get none and the policy is unchanged);
    the imitation, replay and safety terms are left out. Logged: the same A3C figures (their values unchanged).
    ``safety`` false (``algo.safety_start_frames`` not yet reached) leaves the safety term out.
    """
    if batch.batch_dims != 2:
        raise ValueError(f"expected a [B, T] batch, got batch_size {tuple(batch.batch_size)}")
    if hidden is None:
        batch = losses.trunk(batch.copy())
    else:
        if tuple(hidden.shape[:2]) != tuple(batch.batch_size):
            raise ValueError(f"hidden {list(hidden.shape)} does not fit the batch {list(batch.batch_size)}")
        batch = batch.copy()
        batch.set("hidden", hidden)
    if critic_only:
        batch.set("hidden", batch.get("hidden").detach())
    logs: dict[str, float] = {}
    total = torch.zeros(())
    if not is_demo or losses.a3c_loss_on_demo or critic_only:
        with torch.no_grad():
            values = state_values(losses, batch)
        targets = TensorDict(
            {
                "state_value": values,
                "next": {
                    "state_value": next_state_values(losses, batch, values),
                    "reward": batch.get(("next", "reward")),
                    "done": batch.get(("next", "done")),
                    "terminated": batch.get(("next", "terminated")),
                },
            },
            batch_size=batch.batch_size,
        )
        losses.estimator(targets)
        batch.set("advantage", targets.get("advantage"))
        batch.set("value_target", targets.get("value_target"))
        out = losses.a2c(batch)
        zero = torch.zeros(())  # A2CLoss leaves out the entropy terms when entropy_coeff is 0
        bonus, entropy = out.get("loss_entropy", zero), out.get("entropy", zero)
        total = (
            out["loss_critic"]
            if critic_only
            else losses.policy_coeff * out["loss_objective"] + out["loss_critic"] + bonus
        )
        logs.update(
            objective=out["loss_objective"].item(),
            critic=out["loss_critic"].item(),
            entropy_bonus=bonus.item(),
            entropy=entropy.item(),
        )
        ev = explained_variance(values, targets.get("value_target"))
        if ev == ev:  # not NaN: a window whose targets do not vary says nothing about the critic
            logs["explained_variance"] = ev
    if critic_only:
        return total, logs
    if is_demo:
        out = losses.imitation(batch)
        total = total + out["loss_imitation"]
        logs.update(imitation=out["loss_imitation"].item(), imitation_agreement=out["imitation_agreement"].item())
        if losses.imitation.target != "action":
            logs["imitation_target_entropy"] = out["imitation_target_entropy"].item()
        logs["policy_bomb_prob"] = policy_bomb_prob(losses, batch)
    if losses.safety_coeff > 0 and safety:
        term, unsafe = safety_loss(losses, batch)
        total = total + losses.safety_coeff * term
        logs.update(safety=(losses.safety_coeff * term).item(), unsafe_mass=unsafe.item())
    if losses.student_head is not None and losses.student_coeff > 0:
        term, student_logs = student_loss(losses, batch)
        total = total + losses.student_coeff * term
        logs.update(student_logs)
    if losses.safety_net is not None and losses.safety_net_coeff > 0:
        bce, net_logs = safety_net_loss(losses, batch)
        total = total + losses.safety_net_coeff * bce
        logs.update(net_logs)
    if replay is not None:
        out = losses.replay(replay)
        term = replay_weight * out["loss_imitation"]
        total = total + term
        logs.update(replay_loss=term.item(), replay_agreement=out["imitation_agreement"].item())
    return total, logs
