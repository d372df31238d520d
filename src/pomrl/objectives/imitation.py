"""Planner imitation (the paper's auxiliary task): cross-entropy between the planner's action and the policy."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import ProbabilisticTensorDictSequential
from tensordict.utils import NestedKey
from torchrl.objectives.common import LossModule


class PlannerImitationLoss(LossModule):
    """``L_PI = -mean_i log pi(a_MCTS^i | s^i)`` over demonstrator samples, times ``coeff`` (the paper's lambda_PI).

    Args:
        actor_network: a probabilistic actor with ``get_dist`` (e.g. the policy head reading ``hidden``, or the
            full policy operator reading ``observation``).

    Keyword Args:
        coeff: the weight lambda_PI (paper: 1).

    Input keys: the actor's in_keys and ``expert_action`` (int64, the planner's chosen action); optionally a
    boolean ``mask`` key (``set_keys(mask="is_demo")``) marking the rows that carry a demonstration: rows where it
    is false are left out of the mean (an all-false batch gives a zero loss, not NaN).

    Output keys: ``loss_imitation`` (scalar, already weighted) and, for logging, ``imitation_agreement`` (the
    fraction of demonstrator samples where the policy's most likely action is the planner's action) and
    ``imitation_nll`` (the unweighted mean negative log-likelihood).
    """

    @dataclass
    class _AcceptedKeys:
        """Configurable keys: ``expert_action`` (the planner's action) and ``mask`` (None: every row counts)."""

        expert_action: NestedKey = "expert_action"
        mask: NestedKey | None = None

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    out_keys = ["loss_imitation", "imitation_agreement", "imitation_nll"]

    def __init__(self, actor_network: ProbabilisticTensorDictSequential, *, coeff: float = 1.0) -> None:
        super().__init__()
        if coeff < 0:
            raise ValueError(f"imitation coeff must be >= 0, got {coeff}")
        self.actor_network = actor_network
        self.register_buffer("coeff", torch.tensor(float(coeff)))

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        """No value estimator: nothing to forward."""

    @property
    def in_keys(self) -> list[NestedKey]:
        keys = [*self.actor_network.in_keys, self.tensor_keys.expert_action]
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
        if self.tensor_keys.mask is None:
            mean_nll, agreement = nll.mean(), agree.mean()
        else:
            m = tensordict.get(self.tensor_keys.mask).reshape(nll.shape).to(nll.dtype)
            n = m.sum().clamp_min(1.0)
            mean_nll, agreement = (nll * m).sum() / n, (agree * m).sum() / n
        return TensorDict(
            {
                "loss_imitation": self.coeff * mean_nll,
                "imitation_agreement": agreement.detach(),
                "imitation_nll": mean_nll.detach(),
            },
            batch_size=[],
        )
