"""Train A3C / PI-A3C: ``python -m pomrl.train [opp=static] [k=1] [rollouts=75] [seed=0] [key=value ...]``.

Reads top to bottom: check the command line's config-group choices, let Hydra compose ``conf/config.yaml``,
validate the whole config (and the resumed run, with ``resume=<run dir>``) before any process starts or any
file is written, write ``config.yaml`` into the run directory, run the Hogwild workers
(:func:`pomrl.a3c.runner.run_training`), report.

Exit status: 0 finished, 1 a worker failed (its traceback is printed), 2 bad configuration (one line on stderr,
nothing written), 130 interrupted by SIGINT / SIGTERM (after the final checkpoint). See ``docs/training.md``.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
GROUPS = ("env", "opp", "demo", "algo", "model", "logger", "variant")
INT_KEYS = ("total_frames", "workers", "k", "rollouts", "seed", "stats_window")
AUTO = "auto"  # resume=auto: a sweep job continues its own run dir (make sweep EXP=... RESUME=<sweep dir>)


def _run_dir(resume: Any, default: str) -> str:
    """Hydra's run dir: the resumed run's own directory, else the default pattern (also for ``resume=auto``, which
    only means something in a sweep, whose jobs use ``hydra.sweep.dir``)."""
    return str(resume) if resume not in (None, "", "null", "None", AUTO) else default


PAPER_WORKERS = 24  # the paper's A3C workers (24 CPU cores)


def _paper_share(k: Any) -> float:
    """The paper's demonstrator share of the gradient pushes: k of its 24 workers (conf/variant/paper.yaml)."""
    return int(k) / PAPER_WORKERS


def _default_workers(k: Any) -> int:
    """The default worker count: 2 (this machine's cores), and always one more than the demonstrators."""
    return max(2, int(k) + 1)


OmegaConf.register_new_resolver("pomrl_run_dir", _run_dir, replace=True)
OmegaConf.register_new_resolver("pomrl_default_workers", _default_workers, replace=True)
OmegaConf.register_new_resolver("pomrl_paper_share", _paper_share, replace=True)


def budget_spent(counters: dict[str, Any], cfg: dict[str, Any]) -> str | None:
    """Why a run with these checkpoint ``counters`` has spent the budget of ``cfg`` (None if it has not)."""
    frames, wall = int(counters.get("frames", 0)), float(counters.get("wall_s", 0.0))
    if int(cfg.get("total_frames") or 0) > 0 and frames >= int(cfg["total_frames"]):
        return f"its budget is spent ({frames:,} of total_frames={int(cfg['total_frames']):,} frames)"
    if float(cfg.get("time_limit_s") or 0) > 0 and wall >= float(cfg["time_limit_s"]):
        return f"its budget is spent ({wall:.0f} s of time_limit_s={float(cfg['time_limit_s']):.0f})"
    return None


def auto_resume(cfg: dict[str, Any], run_dir: Path) -> str | None:
    """``resume=auto`` (a resumed sweep): set ``cfg["resume"]`` to ``run_dir`` when it holds a checkpoint whose
    budget is not spent, to None when it holds none (a fresh run); returns the reason to skip the job when its
    budget is spent (its results stay as they are)."""
    from .checkpoint import LAST, load_checkpoint

    cfg["resume"] = None
    if not (run_dir / LAST).is_file():
        return None
    spent = budget_spent(load_checkpoint(run_dir / LAST)["counters"], cfg)
    if spent is None:
        cfg["resume"] = str(run_dir)
    return spent


def job_command() -> list[str]:
    """The command line that runs this job alone: ``python -m pomrl.train`` and the job's overrides. For a job of
    a sweep these are the cell's own (``variant=fast_a3c seed=2``, not the sweep's lists) and ``hydra.mode=RUN``
    (an experiment preset sets MULTIRUN), so a model card's ``train_command`` reproduces that one run."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    cmd = ["python", "-m", "pomrl.train", *hc.overrides.task]
    if hc.mode == RunMode.MULTIRUN:
        cmd.append("hydra.mode=RUN")
    return cmd


class ConfigError(ValueError):
    """A bad configuration (exit status 2)."""


def check_group_choices(argv: list[str]) -> None:
    """Reject ``group=name`` overrides whose ``conf/<group>/<name>.yaml`` does not exist (one line, not Hydra's
    multi-line report). Sweep lists (``opp=static,simple``) are checked item by item; sweep functions are left
    to Hydra."""
    for arg in argv:
        if "=" not in arg or arg.startswith(("-", "+", "~", "hydra")):
            continue
        key, value = arg.split("=", 1)
        if key not in GROUPS or "(" in value:
            continue
        options = sorted(p.stem for p in (CONF_DIR / key).glob("*.yaml"))
        for item in value.split(","):
            if item not in options and item != "null":
                what = "opponent" if key == "opp" else key
                raise ConfigError(f"unknown {what} {item!r} ({key}=); expected one of {options}")


def normalise(cfg: dict[str, Any]) -> dict[str, Any]:
    """Accept integral floats for integer keys (``total_frames=2e6``)."""
    for key in INT_KEYS:
        v = cfg.get(key)
        if isinstance(v, float) and v.is_integer():
            cfg[key] = int(v)
    return cfg


def _remove_if_empty(run_dir: Path) -> None:
    """Undo Hydra's early ``mkdir`` of the run directory (and of an empty ``runs/`` above it)."""
    for d in (run_dir, run_dir.parent):
        try:
            if d.resolve() != Path.cwd().resolve() and d.is_dir() and not any(d.iterdir()):
                d.rmdir()
        except OSError:
            return


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def hydra_main(dcfg: DictConfig) -> None:
    """The Hydra task: validate, then train in the run directory (see the module docstring)."""
    from hydra.core.hydra_config import HydraConfig

    from .a3c.config import check_resume, validate_train_config

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    made_by_hydra = not any(run_dir.iterdir())  # Hydra creates the run dir before calling us
    try:
        cfg = normalise(OmegaConf.to_container(dcfg, resolve=True))
        if cfg.get("resume") == AUTO:
            spent = auto_resume(cfg, run_dir)
            if spent:
                print(f"pomrl.train: skipping {run_dir}: {spent}", file=sys.stderr)
                return
        validate_train_config(cfg)
        if cfg.get("resume") and made_by_hydra:
            raise ValueError(f"resume={cfg['resume']}: no such run directory")
        ckpt = check_resume(cfg["resume"], cfg) if cfg.get("resume") else None
    except Exception as e:  # ValueError from validation, omegaconf interpolation errors
        if made_by_hydra:
            _remove_if_empty(run_dir)
        msg = " ".join(str(e).split())
        print(f"pomrl.train: error: {msg}", file=sys.stderr)
        sys.exit(2)

    if ckpt is None:
        header = f"# pomrl.train config (resolved); command: {shlex.join(job_command())}\n"
        (run_dir / "config.yaml").write_text(header + OmegaConf.to_yaml(OmegaConf.create(cfg)))
    from .a3c.runner import run_training

    with open(run_dir / "train.log", "a") as log:  # the run's own log: every status line, also on stderr
        stream = _Tee(sys.stderr, log)
        result = run_training(cfg, run_dir, resume_ckpt=ckpt, stream=stream)
        reward = (result.last_row or {}).get("train/reward_mean", float("nan"))
        print(
            f"pomrl.train: {result.status}: {result.frames:,} frames, {result.episodes:,} episodes, "
            f"{result.updates:,} updates in {result.wall_s:.0f} s; train reward {reward:.3f} "
            f"(last {cfg['stats_window']} episodes); run dir {run_dir}",
            file=stream,
        )
        for line in result.eval_lines or []:  # the evaluation (eval.json): the greedy `eval: ...` line last
            print(line, file=stream, flush=True)
    if result.status == "failed":
        sys.exit(1)
    if result.status == "interrupted":
        sys.exit(130)


class _Tee:
    """A text stream writing to the console (stderr) and the run's train.log."""

    def __init__(self, console, log) -> None:
        self.console, self.log = console, log
        self.streams = (console, log)

    def write(self, text: str) -> int:
        for s in self.streams:
            s.write(text)
        return len(text)

    def flush(self) -> None:
        for s in self.streams:
            s.flush()

    def isatty(self) -> bool:
        return self.console.isatty()


def main() -> None:
    """Command-line entry: the group-choice check, then Hydra."""
    try:
        check_group_choices(sys.argv[1:])
    except ConfigError as e:
        print(f"pomrl.train: error: {e}", file=sys.stderr)
        sys.exit(2)
    hydra_main()


if __name__ == "__main__":
    main()
