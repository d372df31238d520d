"""Config loading for every entry point: where the Hydra configs are, the resolvers they use, the one-line check
of the command line's group choices and renamed keys, composing a config without a run, and ``normalise``.

The configs ship inside the package (``pomrl/conf``: the roots ``config.yaml`` (train), ``evaluate.yaml``,
``play.yaml`` and the groups ``env/ opp/ demo/ algo/ model/ logger/ variant/ experiment/ hydra/launcher/``), so a
regular ``pip install`` works from any directory. A user's own config directory (``--config-dir DIR``, Hydra's
option) is searched first: it can add options to a group (``DIR/opp/mine.yaml``, then ``opp=mine``) or replace
one. Importing this module registers the resolvers (``${pomrl_run_dir:...}`` and the like) the configs use.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

#: the package's Hydra config directory
CONF_DIR = Path(__file__).resolve().parent / "conf"
#: the config groups each root composes (those a ``group=name`` override is checked against)
GROUPS: dict[str, tuple[str, ...]] = {
    "config": ("env", "opp", "demo", "algo", "model", "logger", "variant"),
    "evaluate": ("env", "opp", "demo"),
    "play": ("env", "opp", "demo"),
    "distill": ("env",),
}
#: keys that moved: an override of the old key is refused with one line naming the new one
RENAMED: dict[str, dict[str, str]] = {
    "config": {"algo.rollout": "algo.collect"},
    "evaluate": {"opponent_model": "demo.opponent_model"},
    "play": {"opponent_model": "demo.opponent_model"},
}
INT_KEYS = ("total_frames", "workers", "k", "rollouts", "seed", "stats_window")
AUTO = "auto"  # resume=auto: a sweep job continues its own run dir (make sweep EXP=... RESUME=<sweep dir>)
PAPER_WORKERS = 24  # the paper's A3C workers (24 CPU cores)


class ConfigError(ValueError):
    """A bad configuration (exit status 2)."""


def _run_dir(resume: Any, default: str) -> str:
    """Hydra's run dir: the resumed run's own directory, else the default pattern (also for ``resume=auto``, which
    only means something in a sweep, whose jobs use ``hydra.sweep.dir``)."""
    return str(resume) if resume not in (None, "", "null", "None", AUTO) else default


def _paper_share(k: Any) -> float:
    """The paper's demonstrator share of the gradient pushes: k of its 24 workers (pomrl/conf/variant/paper.yaml)."""
    return int(k) / PAPER_WORKERS


def _default_workers(k: Any) -> int:
    """The default worker count: 2 (this machine's cores), and always one more than the demonstrators."""
    return max(2, int(k) + 1)


OmegaConf.register_new_resolver("pomrl_run_dir", _run_dir, replace=True)
OmegaConf.register_new_resolver("pomrl_default_workers", _default_workers, replace=True)
OmegaConf.register_new_resolver("pomrl_paper_share", _paper_share, replace=True)


def config_dirs(argv: Sequence[str]) -> list[Path]:
    """The config directories an entry point searches: those of ``--config-dir DIR`` / ``-cd DIR`` /
    ``--config-dir=DIR`` in ``argv`` (first), then the package's :data:`CONF_DIR`."""
    dirs: list[Path] = []
    for i, arg in enumerate(argv):
        if arg in ("--config-dir", "-cd") and i + 1 < len(argv):
            dirs.append(Path(argv[i + 1]))
        elif arg.startswith("--config-dir="):
            dirs.append(Path(arg.split("=", 1)[1]))
    return dirs + [CONF_DIR]


def group_options(group: str, dirs: Iterable[Path] = (CONF_DIR,)) -> list[str]:
    """The options of config group ``group`` (the ``<group>/<name>.yaml`` files of ``dirs``), sorted."""
    return sorted({p.stem for d in dirs for p in (Path(d) / group).glob("*.yaml")})


def check_group_choices(argv: Sequence[str], config_name: str = "config") -> None:
    """Reject ``group=name`` overrides whose ``<group>/<name>.yaml`` exists in no config directory, and overrides
    of renamed keys; :class:`ConfigError` with one line (not Hydra's multi-line report). Sweep lists
    (``opp=static,simple``) are checked item by item; sweep functions are left to Hydra."""
    dirs = config_dirs(argv)
    renamed = RENAMED.get(config_name, {})
    sections = _sections(config_name)
    for arg in argv:
        if "=" not in arg or arg.startswith(("-", "~", "hydra")):
            continue
        key, value = arg.lstrip("+").split("=", 1)
        if key in renamed:
            raise ConfigError(f"{key}= is now {renamed[key]}= (the old key is gone)")
        if not arg.startswith("+") and key in sections and not value.startswith("{"):
            raise ConfigError(
                f"{key} is a section of the {config_name} config, not a value: set one of its keys "
                f"({', '.join(f'{key}.{k}=' for k in sections[key])})"
            )
        if arg.startswith("+") or key not in GROUPS.get(config_name, ()) or "(" in value:
            continue
        options = group_options(key, dirs)
        for item in value.split(","):
            if item not in options and item != "null":
                what = "opponent" if key == "opp" else key
                raise ConfigError(f"unknown {what} {item!r} ({key}=); expected one of {options}")


def _sections(config_name: str) -> dict[str, list[str]]:
    """The dict-valued top-level keys of the root ``config_name.yaml`` that are not config groups (e.g. distill's
    ``model``), with their keys: ``section=value`` would replace a section with a value (Hydra's error spans lines)."""
    path = CONF_DIR / f"{config_name}.yaml"
    if not path.is_file():
        return {}
    root = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    skip = {"defaults", "hydra", *GROUPS.get(config_name, ())}
    return {k: list(v) for k, v in root.items() if isinstance(v, dict) and k not in skip}


def check_renamed(cfg: Any, config_name: str = "config") -> None:
    """A composed config that still holds a renamed key (from a user's own config files): :class:`ConfigError`."""
    for old, new in RENAMED.get(config_name, {}).items():
        node = cfg
        for part in old.split("."):
            node = node.get(part) if hasattr(node, "get") else None
            if node is None:
                break
        else:
            raise ConfigError(f"{old} is now {new} (the old key is gone)")


def normalise(cfg: dict[str, Any]) -> dict[str, Any]:
    """Accept integral floats for integer keys (``total_frames=2e6``)."""
    for key in INT_KEYS:
        v = cfg.get(key)
        if isinstance(v, float) and v.is_integer():
            cfg[key] = int(v)
    return cfg


def compose(config_name: str = "config", overrides: Sequence[str] = (), resolve: bool = True) -> Any:
    """The config ``config_name`` of the package composed with ``overrides`` (Hydra's compose API, no run
    directory): a plain dict (resolved and normalised) with ``resolve=True``, else the DictConfig."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = hydra_compose(config_name=config_name, overrides=list(overrides))
    return normalise(OmegaConf.to_container(cfg, resolve=True)) if resolve else cfg
