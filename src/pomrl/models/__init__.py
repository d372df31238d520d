"""The learner's networks as torchrl modules (see :mod:`pomrl.models.actor_critic`)."""

from .actor_critic import MODEL_DEFAULTS, NUM_ACTIONS, ActingPolicy, make_actor_critic, model_options, num_parameters

__all__ = ["MODEL_DEFAULTS", "ActingPolicy", "NUM_ACTIONS", "make_actor_critic", "model_options", "num_parameters"]
