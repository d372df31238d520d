"""pomrl.sim: the pure, numba-compiled Mini-Pommerman game core (imports no torch).

Public API: the layout constants (:mod:`.constants`), :func:`reset` (board generation), :func:`step` /
:func:`step_ws` (one game step in place), :func:`reward`, :func:`result`, :func:`is_done`, batched helpers
(:mod:`.batch`), JSON in/out (:mod:`.jsonio`) and ASCII render/parse (:mod:`.ascii`).
"""

from .constants import STATE_SIZE
from .core import copy_state, is_done, new_state, new_workspace, result, reward, step, step_ws
from .generate import reset
from .jsonio import state_from_json, state_from_reference_json, state_to_json, state_to_reference_json
from .rng import make_rng, make_rngs

__all__ = [
    "STATE_SIZE",
    "copy_state",
    "is_done",
    "make_rng",
    "make_rngs",
    "new_state",
    "new_workspace",
    "reset",
    "result",
    "reward",
    "state_from_json",
    "state_from_reference_json",
    "state_to_json",
    "state_to_reference_json",
    "step",
    "step_ws",
]
