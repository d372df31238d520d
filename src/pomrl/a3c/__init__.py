"""Hogwild A3C / PI-A3C from torchrl parts: shared model and Adam, worker processes, the run's parent loop.

See ``docs/training.md``. Entry point: ``python -m pomrl.train`` (:mod:`pomrl.train`); programmatic use:
:func:`pomrl.a3c.runner.run_training`.
"""

from .config import check_resume, config_differences, validate_train_config
from .shared import SharedAdam, SharedCounters, make_counters, push_gradients

__all__ = [
    "SharedAdam",
    "SharedCounters",
    "check_resume",
    "config_differences",
    "make_counters",
    "push_gradients",
    "validate_train_config",
]
