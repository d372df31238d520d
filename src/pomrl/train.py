"""Train A3C / PI-A3C: ``python -m pomrl.train [opp=static] [k=1] [rollouts=75] [seed=0] [key=value ...]``.

Reads top to bottom: check the command line's config-group choices, let Hydra compose ``pomrl/conf/config.yaml``,
validate the whole config (and the resumed run, with ``resume=<run dir>``; with ``init=<run dir or .pt>`` the
checkpoint whose network weights a fresh run starts from, e.g. a ``pomrl.distill`` student) before any process
starts or any file is written, write ``config.yaml`` into the run directory, run the Hogwild workers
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

from .cli import RESUMED, Tee, check_choices_or_exit, fail, remove_if_empty
from .config import AUTO, CONF_DIR, check_renamed, normalise
from .config import check_group_choices as _check_choices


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


def hydra_quoted(value: str) -> str:
    """``value`` as a Hydra override value: single-quoted (a path such as ``cell=variant=x/seed=0`` holds ``=``,
    which an unquoted value may not)."""
    return "'" + value.replace("'", "\\'") + "'"


def job_command(resume: str | None = None) -> list[str]:
    """The command line that runs this job alone: ``python -m pomrl.train`` and the job's overrides. For a job of
    a sweep these are the cell's own (``variant=fast_a3c seed=2``, not the sweep's lists) and ``hydra.mode=RUN``
    (an experiment preset sets MULTIRUN), so a model card's ``train_command`` reproduces that one run. A resumed
    sweep's ``resume=auto`` becomes ``resume='<the run directory it continues>'`` (``resume``, relative to the
    working directory where it lies below it), and is left out where the job started fresh: alone, ``auto``
    would start a new run."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    task, auto = list(hc.overrides.task), f"resume={AUTO}"
    if auto in task:
        where = Path(resume).resolve() if resume else None
        if where is not None and where.is_relative_to(Path.cwd()):
            where = where.relative_to(Path.cwd())
        i = task.index(auto)
        task[i : i + 1] = [f"resume={hydra_quoted(str(where))}"] if where is not None else []
    cmd = ["python", "-m", "pomrl.train", *task]
    if hc.mode == RunMode.MULTIRUN:
        cmd.append("hydra.mode=RUN")
    return cmd


def check_group_choices(argv: list[str]) -> None:
    """The train root's check of the command line (:func:`pomrl.config.check_group_choices`)."""
    _check_choices(argv, "config")


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def hydra_main(dcfg: DictConfig) -> None:
    """The Hydra task: validate, then train in the run directory (see the module docstring)."""
    from hydra.core.hydra_config import HydraConfig

    from .a3c.config import (
        check_init,
        check_resume,
        is_bare_resume,
        load_resume_checkpoint,
        resumed_config,
        validate_train_config,
    )

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    made_by_hydra = not any(run_dir.iterdir())  # Hydra creates the run dir before calling us
    overrides = list(HydraConfig.get().overrides.task)
    try:
        cfg = normalise(OmegaConf.to_container(dcfg, resolve=True))
        check_renamed(cfg, "config")
        if cfg.get("resume") == AUTO:
            spent = auto_resume(cfg, run_dir)
            if spent:
                print(f"pomrl.train: skipping {run_dir}: {spent}", file=sys.stderr)
                return
        elif cfg.get("resume") and made_by_hydra:
            raise ValueError(f"resume={cfg['resume']}: no such run directory")
        elif cfg.get("resume") and is_bare_resume(overrides):  # the run goes on with its own saved config
            saved = load_resume_checkpoint(cfg["resume"])
            cfg = resumed_config(saved["config"], cfg, overrides)
            spent = budget_spent(saved["counters"], cfg)
            if spent:
                raise ValueError(f"resume={cfg['resume']}: {spent}; raise total_frames= or time_limit_s= to extend it")
        validate_train_config(cfg)
        ckpt = check_resume(cfg["resume"], cfg) if cfg.get("resume") else None
        init = check_init(cfg["init"], cfg) if cfg.get("init") and ckpt is None else None
    except Exception as e:  # ValueError from validation, omegaconf interpolation errors
        if made_by_hydra:
            remove_if_empty(run_dir)
        fail(e, "pomrl.train")

    if ckpt is None:
        header = f"# pomrl.train config (resolved); command: {shlex.join(job_command(cfg.get('resume')))}\n"
        (run_dir / "config.yaml").write_text(header + OmegaConf.to_yaml(OmegaConf.create(cfg)))
    from .a3c.runner import run_training

    with open(run_dir / "train.log", "a") as log:  # the run's own log: every status line, also on stderr
        stream = Tee(sys.stderr, log)
        if ckpt is not None:  # config.yaml keeps the first command; each continuation is recorded here
            print(f"{RESUMED}{shlex.join(job_command(cfg['resume']))}", file=stream, flush=True)
        try:
            result = run_training(cfg, run_dir, resume_ckpt=ckpt, init_ckpt=init, stream=stream)
        except ValueError as e:  # a run that cannot start (e.g. a metrics.csv with a column this version lacks)
            fail(e, "pomrl.train", file=stream)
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


def main() -> None:
    """Command-line entry: the group-choice check, then Hydra."""
    check_choices_or_exit(sys.argv[1:], "config", prog="pomrl.train")
    hydra_main()


if __name__ == "__main__":
    main()
