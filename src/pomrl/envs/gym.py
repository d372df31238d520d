"""A single-game Gymnasium view of Mini-Pommerman, registered as ``"pomrl/MiniPommerman-v0"``.

Registration happens when :mod:`pomrl.envs` is imported::

    import gymnasium
    import pomrl.envs  # registers pomrl/MiniPommerman-v0

    env = gymnasium.make("pomrl/MiniPommerman-v0", opponent="simple")
    obs, info = env.reset(seed=0)   # obs: float32 [28, 8, 8] in [0, 1]; info["action_mask"]: bool [6]

It runs the same compiled game core as :class:`pomrl.envs.MiniPommermanEnv` with one game.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from ..features.planes import NUM_PLANES
from ..sim.constants import NUM_ACTIONS, N
from .games import make_games, reset_games, seed_games, step_games
from .render import render_ansi, render_rgb

GYM_ID = "pomrl/MiniPommerman-v0"


class MiniPommermanGymEnv(gymnasium.Env):
    """One game of Mini-Pommerman against a built-in opponent (Gymnasium API).

    Args: ``opponent`` (static | random | simple | safe_random), ``start_mode`` (reference | random_corners),
    ``tie_mode`` (reference | paper), ``learner_seat`` (random | 0 | 1), ``seed`` (the streams used until
    ``reset(seed=...)`` re-seeds them), ``render_mode`` (None | ansi | rgb_array).

    Observation: ``Box(0, 1, (28, 8, 8), float32)``, the planes of :mod:`pomrl.features` for the learner's seat.
    Action: ``Discrete(6)``. ``info`` holds ``action_mask`` (bool [6]), ``seat`` and ``state`` (the int16 game
    state); on the last step also ``outcome`` (+1/-1/0), ``suicide``, ``kill`` and ``episode_reward``. Every game end is
    ``terminated``; ``truncated`` is always False (see docs/env.md).
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(
        self,
        opponent: str = "static",
        start_mode: str = "random_corners",
        tie_mode: str = "paper",
        learner_seat="random",
        seed: int = 0,
        render_mode: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; expected one of {self.metadata['render_modes']}")
        self.games = make_games(1, opponent, start_mode, tie_mode, learner_seat, seed)
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0.0, 1.0, shape=(NUM_PLANES, N, N), dtype=np.float32)
        self.action_space = spaces.Discrete(NUM_ACTIONS)
        self._actions = np.zeros(1, dtype=np.int64)

    @staticmethod
    def _info(out, final: bool) -> dict:
        info = {"action_mask": out.mask[0], "seat": int(out.seat[0]), "state": out.state[0]}
        if final:
            info["outcome"] = int(out.outcome[0, 0])
            info["suicide"] = bool(out.suicide[0, 0])
            info["kill"] = bool(out.kill[0, 0])
            info["episode_reward"] = float(out.ep_reward[0, 0])
        return info

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            seed_games(self.games, seed)
        out = reset_games(self.games)
        return out.obs[0], self._info(out, final=False)

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in 0..5, got {action!r}")
        self._actions[0] = int(action)
        out = step_games(self.games, self._actions)
        done = bool(out.done[0, 0])
        return out.obs[0], float(out.reward[0, 0]), done, False, self._info(out, final=done)

    def render(self):
        s = self.games.states[0]
        if self.render_mode == "ansi":
            return render_ansi(s, int(self.games.seats[0]))
        if self.render_mode == "rgb_array":
            return render_rgb(s)
        return None


if GYM_ID not in gymnasium.registry:
    gymnasium.register(id=GYM_ID, entry_point="pomrl.envs.gym:MiniPommermanGymEnv")
