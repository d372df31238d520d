"""Planner imitation (the paper's auxiliary task): cross-entropy between the planner's choice and the policy.

The target is the planner's chosen action (the paper), or one of two soft targets built from the root of its
search (``algo.imitation_target``):

- ``action``: one-hot on ``expert_action``; the loss is ``-log pi(a_MCTS | s)`` (the paper's ``L_PI``).
- ``visits``: the root's visit distribution (Expert Iteration / AlphaZero),
  ``p_a = N_a^(1/T) / sum_b N_b^(1/T)`` with ``N`` = ``mcts_visits`` and ``T`` = ``temperature``: ``T = 1`` is
  proportional to the visits, ``T > 1`` flattens it, ``T -> 0`` tends to the argmax and ``T = 0`` *is* the argmax
  (uniform over the most-visited actions when several tie). Actions with no visits get probability 0 at every T.
- ``values``: a Boltzmann distribution over the root's mean action values ``Q`` = ``mcts_values`` (searcher's
  view, rewards in [-1, 1]), ``p_a = exp(Q_a / T) / sum_b exp(Q_b / T)`` over the actions **visited at the root**
  only: an action with no visits has no value estimate (the demonstrator writes 0 there, which is not a neutral
  value) and gets probability 0; ``T = 0`` is uniform over the visited actions of highest ``Q``.

For both soft targets, actions the policy cannot take (probability 0 under a masked policy,
``model.masked_actions``) are dropped from the target and the rest renormalised, so the cross-entropy stays
finite; a row left with no target mass (e.g. a step the planner did not search: all visits 0) carries no
imitation and is left out of the means, like a row the ``mask`` key marks false.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import ProbabilisticTensorDictSequential
from tensordict.utils import NestedKey
from torchrl.objectives.common import LossModule

#: the ``algo.imitation_target`` choices (the first is the paper's)
IMITATION_TARGETS = ("action", "visits", "values")


def check_imitation_target(target: object, temperature: object, what: str = "") -> None:
    """ValueError (one line) unless ``target`` is one of :data:`IMITATION_TARGETS` and ``temperature`` a finite
    number >= 0 (``what`` prefixes the key names, e.g. ``"algo."``)."""
    if target not in IMITATION_TARGETS:
        raise ValueError(f"{what}imitation_target must be {' | '.join(IMITATION_TARGETS)}, got {target!r}")
    t = temperature
    if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t < 0:
        raise ValueError(f"{what}imitation_temperature must be a finite number >= 0, got {temperature!r}")


def soft_target(
    target: str,
    visits: torch.Tensor,
    values: torch.Tensor | None,
    temperature: float,
    allowed: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The ``visits`` or ``values`` target distribution ``[..., 6]`` (see the module docstring) and the rows that
    have one (bool ``[...]``). ``allowed`` (bool ``[..., 6]``, optional) drops the actions the policy cannot take.
    ``values`` is read by the ``values`` target only. Computed without gradient (the targets are data)."""
    visits = visits.detach()
    support = visits > 0
    if allowed is not None:
        support = support & allowed
    has_target = support.any(-1)
    if target == "visits":
        score = visits.clamp_min(1e-30).log()
    elif target == "values":
        if values is None:
            raise ValueError("soft_target: the values target needs the root's mean values")
        score = values.detach()
    else:
        raise ValueError(f"soft_target: target must be visits | values, got {target!r}")
    score = score.to(torch.float32).masked_fill(~support, float("-inf"))
    score = torch.where(has_target.unsqueeze(-1), score, torch.zeros_like(score))  # rows without a target: unused
    if temperature == 0:
        p = (score == score.amax(-1, keepdim=True)).to(torch.float32)
        p = p / p.sum(-1, keepdim=True)
    else:
        p = torch.softmax(score / temperature, dim=-1)
    return p, has_target


class PlannerImitationLoss(LossModule):
    """``L_PI = mean_i CE(target^i, pi(. | s^i))`` over demonstrator samples, times ``coeff`` (the paper's
    lambda_PI); with the default ``target="action"`` this is ``-mean_i log pi(a_MCTS^i | s^i)``.

    Args:
        actor_network: a probabilistic actor with ``get_dist`` (e.g. the policy head reading ``hidden``, or the
            full policy operator reading ``observation``).

    Keyword Args:
        coeff: the weight lambda_PI (paper: 1).
        target: ``action`` (paper) | ``visits`` | ``values`` (see the module docstring).
        temperature: ``T`` of the soft targets (>= 0; 0 = argmax); unused by ``action``.

    Input keys: the actor's in_keys and ``expert_action`` (int64, the planner's chosen action); with a soft target
    also ``mcts_visits`` (root visit counts ``[..., 6]``) and, for ``values``, ``mcts_values`` (root mean values
    ``[..., 6]``); optionally a boolean ``mask`` key (``set_keys(mask="is_demo")``) marking the rows that carry a
    demonstration: rows where it is false are left out of the means (an all-false batch gives a zero loss, not
    NaN).

    Output keys: ``loss_imitation`` (scalar, already weighted) and, for logging, ``imitation_agreement`` (the
    fraction of demonstrator samples where the policy's most likely action is the planner's action),
    ``imitation_nll`` (the mean ``-log pi(a_MCTS | s)``, unweighted, whatever the target: comparable across
    targets) and ``imitation_target_entropy`` (the mean entropy of the target in nats; 0 for ``action``).
    """

    @dataclass
    class _AcceptedKeys:
        """Configurable keys: ``expert_action`` (the planner's action), ``visits`` / ``values`` (the root's
        statistics, read by the soft targets) and ``mask`` (None: every row counts)."""

        expert_action: NestedKey = "expert_action"
        visits: NestedKey = "mcts_visits"
        values: NestedKey = "mcts_values"
        mask: NestedKey | None = None

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    out_keys = ["loss_imitation", "imitation_agreement", "imitation_nll", "imitation_target_entropy"]

    def __init__(
        self,
        actor_network: ProbabilisticTensorDictSequential,
        *,
        coeff: float = 1.0,
        target: str = "action",
        temperature: float = 1.0,
    ) -> None:
        super().__init__()
        if coeff < 0:
            raise ValueError(f"imitation coeff must be >= 0, got {coeff}")
        check_imitation_target(target, temperature)
        self.actor_network = actor_network
        self.target = target
        self.temperature = float(temperature)
        self.register_buffer("coeff", torch.tensor(float(coeff)))

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        """No value estimator: nothing to forward."""

    @property
    def target_keys(self) -> list[NestedKey]:
        """The keys the target is built from (besides the actor's inputs)."""
        keys = [self.tensor_keys.expert_action]
        if self.target != "action":
            keys.append(self.tensor_keys.visits)
        if self.target == "values":
            keys.append(self.tensor_keys.values)
        return keys

    @property
    def in_keys(self) -> list[NestedKey]:
        keys = [*self.actor_network.in_keys, *self.target_keys]
        if self.tensor_keys.mask is not None:
            keys.append(self.tensor_keys.mask)
        return keys

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Compute the weighted imitation loss on ``tensordict`` (any batch shape)."""
        expert = tensordict.get(self.tensor_keys.expert_action)
        if expert.dtype.is_floating_point or expert.requires_grad:
            raise ValueError(f"{self.tensor_keys.expert_action!r} must hold integer actions, got {expert.dtype}")
        inputs = tensordict.select(*self.actor_network.in_keys, strict=False).copy()
        dist = self.actor_network.get_dist(inputs)
        nll = -dist.log_prob(expert)
        agree = (dist.logits.argmax(-1) == expert).to(nll.dtype)
        rows = None
        if self.tensor_keys.mask is not None:
            rows = tensordict.get(self.tensor_keys.mask).reshape(nll.shape).to(torch.bool)
        if self.target == "action":
            loss, entropy = nll, torch.zeros_like(nll)
        else:
            logp = dist.logits  # normalised log-probabilities (-inf where a masked policy forbids an action)
            visits = tensordict.get(self.tensor_keys.visits)
            values = tensordict.get(self.tensor_keys.values) if self.target == "values" else None
            p, has_target = soft_target(self.target, visits, values, self.temperature, torch.isfinite(logp))
            zero = p == 0
            loss = -(p * logp.masked_fill(zero, 0.0)).sum(-1)
            entropy = -(p * p.masked_fill(zero, 1.0).log()).sum(-1)
            rows = has_target if rows is None else rows & has_target
        if rows is None:
            mean_loss, mean_nll, agreement, mean_entropy = loss.mean(), nll.mean(), agree.mean(), entropy.mean()
        else:
            m = rows.to(nll.dtype)
            n = m.sum().clamp_min(1.0)

            def mean(x: torch.Tensor) -> torch.Tensor:
                return torch.where(rows, x, torch.zeros_like(x)).sum() / n

            mean_loss, mean_nll, agreement, mean_entropy = mean(loss), mean(nll), mean(agree), mean(entropy)
        return TensorDict(
            {
                "loss_imitation": self.coeff * mean_loss,
                "imitation_agreement": agreement.detach(),
                "imitation_nll": mean_nll.detach(),
                "imitation_target_entropy": mean_entropy.detach(),
            },
            batch_size=[],
        )
