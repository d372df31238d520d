"""Losses: torchrl's A2CLoss + TD1 n-step returns (A3C) and the planner-imitation term (PI-A3C)."""

from .a3c import (
    LOSS_DEFAULTS,
    A3CLosses,
    a3c_loss,
    explained_variance,
    loss_options,
    make_a3c_losses,
    next_state_values,
    unsafe_hinge,
)
from .imitation import PlannerImitationLoss

__all__ = [
    "LOSS_DEFAULTS",
    "A3CLosses",
    "PlannerImitationLoss",
    "a3c_loss",
    "explained_variance",
    "loss_options",
    "make_a3c_losses",
    "next_state_values",
    "unsafe_hinge",
]
