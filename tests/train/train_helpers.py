"""Helpers for the training tests: module-level factories (spawned workers import them by name) and a runner
for the ``python -m pomrl.train`` command line."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

#: a tiny run: 2 worker processes (rank 0 a demonstrator with 4 rollouts), 4 games each, 5-step windows
TINY = [
    "workers=2",
    "k=1",
    "rollouts=4",
    "env.num_envs=4",
    "algo.t_max=5",
    "log_every_s=1",
    "checkpoint_every_s=2",
    "progress=false",
]


def compose_cfg(*overrides: str) -> dict:
    """The resolved train config for ``overrides`` (Hydra compose, no run directory)."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from pomrl.train import CONF_DIR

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
