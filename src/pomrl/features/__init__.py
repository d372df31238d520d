"""pomrl.features: the learner's view, 28 seat-relative planes in [0, 1], an opponent tracker and an action mask.

See :mod:`pomrl.features.planes` and ``docs/features.md``. All functions are numba ``@njit`` (callable from other
compiled code) except the ``new_*`` allocators.
"""

from .planes import (
    NUM_PLANES,
    PLANE_NAMES,
    TRACKER_SIZE,
    action_mask,
    action_mask_batch,
    featurize,
    featurize_batch,
    featurize_flat,
    new_planes,
    new_tracker,
    new_trackers,
    reset_tracker,
    reset_tracker_batch,
    update_tracker,
    update_tracker_batch,
)

__all__ = [
    "NUM_PLANES",
    "PLANE_NAMES",
    "TRACKER_SIZE",
    "action_mask",
    "action_mask_batch",
    "featurize",
    "featurize_batch",
    "featurize_flat",
    "new_planes",
    "new_tracker",
    "new_trackers",
    "reset_tracker",
    "reset_tracker_batch",
    "update_tracker",
    "update_tracker_batch",
]
