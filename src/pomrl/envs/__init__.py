"""pomrl.envs: the batched TorchRL env :class:`MiniPommermanEnv`, :func:`make_env`, and the Gymnasium env.

Importing this package registers ``"pomrl/MiniPommerman-v0"`` with Gymnasium (``import pomrl.envs`` then
``gymnasium.make("pomrl/MiniPommerman-v0", opponent="simple")``).
"""

from . import gym as _gym  # noqa: F401  (registers pomrl/MiniPommerman-v0)
from .gym import GYM_ID, MiniPommermanGymEnv
from .mini_pommerman import MiniPommermanEnv, make_env

__all__ = ["GYM_ID", "MiniPommermanEnv", "MiniPommermanGymEnv", "make_env"]
