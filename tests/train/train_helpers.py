"""Helpers for the training tests: module-level factories (spawned workers import them by name) and a runner
for the ``python -m pomrl.train`` command line."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

#: a tiny run: 2 worker processes (rank 0 a demonstrator with 4 rollouts), 4 games each, 5-step windows, an
#: end-of-run evaluation of 4 games per policy mode
TINY = [
    "workers=2",
    "k=1",
    "rollouts=4",
    "env.num_envs=4",
    "algo.t_max=5",
    "log_every_s=1",
    "checkpoint_every_s=2",
    "progress=false",
    "eval_games=4",
]


def compose_cfg(*overrides: str) -> dict:
    """The resolved train config for ``overrides`` (Hydra compose, no run directory)."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from pomrl.config import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(overrides))
    return OmegaConf.to_container(cfg, resolve=True)


def train_cli(args: list[str], cwd: Path, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run ``python -m pomrl.train ARGS`` in ``cwd``; returns the completed process (text output)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run(
        [sys.executable, "-m", "pomrl.train", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def failing_env_factory(cfg, num_envs, seed):
    """An env factory that fails inside the worker process."""
    raise RuntimeError("boom: the env factory failed on purpose")


def make_bandit_env(num_envs: int, good_action: int = 2, seed: int = 0):
    """A one-step contextual-free bandit as a batched torchrl env with the training keys: every step ends the
    episode with reward +1 for ``good_action`` and -1 otherwise (a learning check of the update path)."""
    import torch
    from tensordict import TensorDict
    from torchrl.data import Bounded, Categorical, Composite, Unbounded
    from torchrl.envs import EnvBase

    class BanditEnv(EnvBase):
        batch_locked = True

        def __init__(self):
            super().__init__(batch_size=torch.Size([num_envs]))
            B = (num_envs,)
            self.observation_spec = Composite(
                observation=Bounded(0.0, 1.0, shape=(*B, 28, 8, 8), dtype=torch.float32),
                episode_reward=Unbounded(shape=(*B, 1)),
                outcome=Bounded(-1, 1, shape=(*B, 1), dtype=torch.int64),
                suicide=Categorical(2, shape=(*B, 1), dtype=torch.bool),
                shape=B,
            )
            self.action_spec = Categorical(6, shape=B)
            self.reward_spec = Unbounded(shape=(*B, 1))
            self.gen = torch.Generator().manual_seed(seed)

        def _obs(self, reward=None):
            B = self.batch_size
            r = torch.zeros(*B, 1) if reward is None else reward
            return TensorDict(
                {
                    "observation": torch.rand(*B, 28, 8, 8, generator=self.gen),
                    "episode_reward": r,
                    "outcome": r.sign().long(),
                    "suicide": torch.zeros(*B, 1, dtype=torch.bool),
                },
                batch_size=B,
            )

        def _reset(self, td, **kwargs):
            return self._obs()

        def _step(self, td):
            r = torch.where(td["action"] == good_action, 1.0, -1.0).unsqueeze(-1)
            out = self._obs(r)
            done = torch.ones(*self.batch_size, 1, dtype=torch.bool)
            out.update({"reward": r, "done": done, "terminated": done.clone(), "truncated": ~done})
            return out

        def _set_seed(self, s):
            self.gen.manual_seed(int(s or 0))

    return BanditEnv()


def bandit_env_factory(cfg, num_envs, seed):
    """Worker env factory for the bandit."""
    return make_bandit_env(num_envs, seed=seed % 2**31)
