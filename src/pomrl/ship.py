"""Ship a trained policy: ``python -m pomrl.ship RUN_DIR NAME [--checkpoint best.pt] [--out models] [--force]``
(``make ship``).

Writes ``<out>/<NAME>.pt``, a small checkpoint of kind ``model`` (the network's weights, the resolved train config
and the run's counters; no optimiser state, no RNG: :mod:`pomrl.checkpoint`), loadable by
:func:`pomrl.checkpoint.load_policy` and ``python -m pomrl.evaluate agent=checkpoint ckpt=<out>/<NAME>.pt``, and
its model card ``<out>/<NAME>.json``: the name, file hash and size, algorithm / opponent / k, frames, episodes,
updates and wall time, the command that trained it (``config.yaml``'s header line), the last training row of
``metrics.csv``, the evaluation (greedy and sampled policy: W/L/T, mean reward with its 95% CI, kills,
suicides, mean length, seed, and the ``pomrl.evaluate`` command that reproduces it on the shipped file) and the
resolved config.

The weights are the run's ``final.pt`` (else ``last.pt``), or the file named by ``--checkpoint`` (``best.pt``: the
weights that ``eval_select`` chose). A run that evaluates its student head (``eval_head: student``) ships the
student: the plain network of :func:`pomrl.models.actor_critic.student_as_policy`, acting with no filter (the
card's ``source.head``), so every loader plays the agent that the run evaluated. The evaluation is the run's own
end-of-run evaluation (``eval.json``; for ``best.pt`` its ``best.test``) when it is of those weights (same frame
count); otherwise (an older run, ``eval_games=0``, a run stopped by SIGKILL) it is played here with the run's
evaluation settings (200 games by default, both modes).
The names of the shipped agents are ``pi_a3c_static``, ``pi_a3c_simple``, ``a3c_static`` and ``a3c_simple``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import re
import shlex
import time
from pathlib import Path
from typing import Any

SHIPPED_NAMES = ("pi_a3c_static", "pi_a3c_simple", "a3c_static", "a3c_simple")
NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
#: the first line of a run's config.yaml: a training run's, or a distillation's (``python -m pomrl.distill``)
HEADERS = ("# pomrl.train config (resolved); command: ", "# pomrl.distill config (resolved); command: ")


def train_command(run_dir: Path) -> str | None:
    """The command line that started the run (``config.yaml``'s header line), or None."""
    try:
        first = (run_dir / "config.yaml").read_text().splitlines()[0]
    except (OSError, IndexError):
        return None
    for header in HEADERS:
        if first.startswith(header):
            return first[len(header) :]
    return None


def resume_commands(run_dir: Path) -> list[str]:
    """The commands that continued the run (``resume=``), in order, from its ``train.log``; [] when none. A
    continuation that stopped before training (its next line another continuation, or ``pomrl.train: error:``)
    is not one."""
    from .cli import RESUMED, TRAIN_ERROR

    try:
        lines = (run_dir / "train.log").read_text().splitlines()
    except OSError:
        return []
    after = [*lines[1:], ""]
    return [
        line[len(RESUMED) :]
        for line, nxt in zip(lines, after)
        if line.startswith(RESUMED) and not nxt.startswith((RESUMED, TRAIN_ERROR))
    ]


def teacher_record(teacher: str | Path | None, search: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """A distilled student's teacher (``config.teacher`` of a ``pomrl.distill`` run): its path, the command that
    trained it and its end-of-run evaluation (W/L/T and mean reward per mode, and its filter), read from its run
    directory (the checkpoint's directory) where that still exists; for ``teacher=mcts`` the search's settings
    (``search``, the run's ``demo`` section); None without a teacher."""
    if not teacher:
        return None
    if str(teacher) == "mcts":
        return {"path": None, "search": dict(search or {})}
    path = Path(teacher)
    run = path if path.is_dir() else path.parent
    record: dict[str, Any] = {"path": str(teacher), "train_command": train_command(run)}
    try:
        entry = json.loads((run / "eval.json").read_text())
    except (OSError, ValueError):
        entry = None
    if isinstance(entry, dict):
        record["eval"] = {
            m: {k: entry[m][k] for k in ("W", "L", "T", "mean_reward") if k in entry[m]}
            for m in entry.get("modes", [])
            if isinstance(entry.get(m), dict)
        }
        record["eval"]["action_filter"] = entry.get("action_filter")
    return record


def last_training_row(run_dir: Path) -> dict[str, float] | None:
    """The last ``metrics.csv`` row written by the training loop (evaluation rows have no ``fps``), its empty
    cells left out; None without a metrics file."""
    from .a3c.metrics import read_metrics

    path = run_dir / "metrics.csv"
    if not path.is_file():
        return None
    m = read_metrics(path)
    rows = [i for i, v in enumerate(m.get("fps", [])) if math.isfinite(v)]
    if not rows:
        return None
    i = rows[-1]
    return {k: float(v[i]) for k, v in m.items() if math.isfinite(v[i])}


def run_eval_entry(run_dir: Path, frames: int, checkpoint: str | None = None) -> dict[str, Any] | None:
    """The run's end-of-run evaluation (``eval.json``) if it is of the checkpoint with ``frames`` frames; for the
    ``checkpoint`` ``best.pt``, the test evaluation of the choice (``eval.json``'s ``best.test``)."""
    from .checkpoint import BEST, RUN_COUNTERS

    try:
        entry = json.loads((run_dir / "eval.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(entry, dict):
        return None
    if checkpoint == BEST:
        best = entry.get("best")
        ok = isinstance(best, dict) and isinstance(best.get("test"), dict) and best.get("frames") == frames
        return {**best["test"], **{k: best[k] for k in RUN_COUNTERS}} if ok else None
    if not entry.get("final") or entry.get("frames") != frames:
        return None
    return {k: v for k, v in entry.items() if k not in ("history", "best")}


def ship(
    run_dir: str | Path,
    name: str,
    out: str | Path = "models",
    force: bool = False,
    log=print,
    checkpoint: str | None = None,
) -> Path:
    """Write ``<out>/<name>.pt`` and ``<out>/<name>.json`` from the run ``run_dir`` (its ``checkpoint`` file, or
    :func:`pomrl.checkpoint.find_checkpoint`'s; see the module docstring); returns the card's path. ValueError
    (one line) for a bad name, a missing run or checkpoint, or an existing file without ``force``."""
    from .a3c.checkpoint_agent import eval_command
    from .a3c.runner import run_evaluation
    from .checkpoint import KINDS, find_checkpoint, load_checkpoint, save_checkpoint

    run_dir, out = Path(run_dir), Path(out)
    if not NAME_RE.fullmatch(name):
        raise ValueError(f"name {name!r}: use letters, digits, '_', '-' or '.' (shipped agents: {SHIPPED_NAMES})")
    if not run_dir.is_dir():
        raise ValueError(f"run {run_dir}: no such run directory")
    src = find_checkpoint(run_dir / checkpoint if checkpoint else run_dir)
    data = load_checkpoint(src, kinds=tuple(KINDS))  # a training run's checkpoint, or a distilled student
    pt, card_path = out / f"{name}.pt", out / f"{name}.json"
    if not force and (pt.exists() or card_path.exists()):
        raise ValueError(f"{pt} or {card_path} exists already (pass --force to replace them)")
    cfg, counters, weights = data["config"], dict(data["counters"]), data["model"]
    frames = int(counters.get("frames", 0))
    student = cfg.get("eval_head", "policy") == "student"
    if student:  # the run's agent is its student head: shipped as the plain network that plays it, no filter
        from .models.actor_critic import student_as_policy

        weights, model_cfg = student_as_policy(weights, cfg["model"])
        algo = {**cfg["algo"], "student_coeff": 0.0}  # the exported network has no student head left to train
        cfg = {**cfg, "model": model_cfg, "algo": algo, "eval_head": "policy", "eval_action_filter": None}
    out.mkdir(parents=True, exist_ok=True)
    save_checkpoint(pt, {"kind": "model", "model": weights, "config": cfg, "counters": counters})

    entry = run_eval_entry(run_dir, frames, src.name)
    evaluated_here = entry is None
    if entry is None:
        ecfg = dict(cfg, eval_games=int(cfg.get("eval_games") or 200), eval_modes=["greedy", "sample"])
        log(f"pomrl.ship: {run_dir} has no evaluation of {src.name}; playing {ecfg['eval_games']} games per mode")
        entry = run_evaluation(ecfg, weights, lambda: False, run_dir, checkpoint=src.name)
    filt = cfg.get("eval_action_filter")  # the filter the evaluation acted with, when not the model's own
    for mode in entry["modes"]:  # the command that reproduces the numbers on the shipped file
        e = entry[mode]
        e["command"] = eval_command(
            str(pt), entry["opp"], entry["games"], entry["seed"], **_modes(entry), mode=mode, action_filter=filt
        )
    blob = pt.read_bytes()
    card = {
        "name": name,
        "file": pt.name,
        "sha256": hashlib.sha256(blob).hexdigest(),
        "bytes": len(blob),
        "algo": cfg.get("algo", {}).get("name"),
        "k": cfg.get("k"),
        "rollouts": cfg.get("demo", {}).get("rollouts") if cfg.get("k") else None,
        "opp": cfg.get("opp", {}).get("name"),
        "seed": cfg.get("seed"),
        "frames": frames,
        "episodes": counters.get("episodes"),
        "updates": counters.get("updates"),
        "wall_s": counters.get("wall_s"),
        "train_command": train_command(run_dir),
        **({"resume_commands": resumed} if (resumed := resume_commands(run_dir)) else {}),
        "source": {"run_dir": str(run_dir), "checkpoint": src.name, **({"head": "student"} if student else {})},
        **({"teacher": teacher_record(cfg.get("teacher"), cfg.get("demo"))} if cfg.get("teacher") else {}),
        "eval": {**entry, "played_by": "pomrl.ship" if evaluated_here else "the training run (eval.json)"},
        "metrics_last_row": last_training_row(run_dir),
        "config": cfg,
        "shipped_at": time.strftime("%Y-%m-%d %H:%M:%S"),
        "ship_command": shlex.join(
            ["python", "-m", "pomrl.ship", str(run_dir), name, *(["--checkpoint", checkpoint] if checkpoint else [])]
        ),
    }
    card_path.write_text(json.dumps(card, indent=1) + "\n")
    return card_path


def _modes(entry: dict[str, Any]) -> dict[str, str]:
    return {"start_mode": entry["start_mode"], "tie_mode": entry["tie_mode"]}


def main(argv: list[str] | None = None) -> None:
    """Entry point (see the module docstring); exit status 2 with one line on a bad argument."""
    from .a3c.runner import eval_lines_of
    from .cli import fail

    p = argparse.ArgumentParser(prog="python -m pomrl.ship", description=__doc__.splitlines()[0])
    p.add_argument("run_dir", help="the training run directory (its final.pt, else last.pt)")
    p.add_argument("name", help=f"the agent's name (shipped agents: {', '.join(SHIPPED_NAMES)})")
    p.add_argument("--checkpoint", default=None, help="the run's checkpoint file to ship, e.g. best.pt (eval_select)")
    p.add_argument("--out", default="models", help="output directory (default: models)")
    p.add_argument("--force", action="store_true", help="replace an existing <out>/<name>.pt / .json")
    args = p.parse_args(argv)
    try:
        card_path = ship(args.run_dir, args.name, args.out, args.force, checkpoint=args.checkpoint)
    except ValueError as e:
        fail(e, "pomrl.ship")
    card = json.loads(card_path.read_text())
    print(f"pomrl.ship: wrote {card_path.with_suffix('.pt')} ({card['bytes']:,} bytes) and {card_path}")
    for line in eval_lines_of(card["eval"]):
        print(line)


if __name__ == "__main__":
    main()
