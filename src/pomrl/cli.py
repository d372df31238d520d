"""Small pieces shared by the command-line entry points (``pomrl.train``, ``pomrl.distill``, ``pomrl.evaluate``,
``pomrl.play``): the one-line error exit, the group-choice check before Hydra, the run directory that a bad
config must not leave behind, and the console + log stream of a run. Never run as a script."""

from __future__ import annotations

import sys
from pathlib import Path

from .config import ConfigError, check_group_choices

__all__ = ["Tee", "check_choices_or_exit", "fail", "remove_if_empty"]


RESUMED = "pomrl.train: resumed; command: "  # train.log's line per continuation (config.yaml keeps the first command)


def error_prefix(prog: str = "") -> str:
    """The start of :func:`fail`'s line: ``<prog>: error: `` (``error: `` without a prog)."""
    return f"{prog + ': ' if prog else ''}error: "


TRAIN_ERROR = error_prefix("pomrl.train")  # train.log's line of a continuation that stopped before training


def fail(msg, prog: str = "", file=None) -> None:
    """Print the one-line error ``[prog: ]error: msg`` on ``file`` (default stderr; a run's :class:`Tee` puts it in
    its log too) and exit with status 2. ``msg`` (a string or an exception) is folded onto one line: every run of
    whitespace, newlines included, becomes one space."""
    line = " ".join(str(msg).split())
    print(f"{error_prefix(prog)}{line}", file=file or sys.stderr, flush=True)
    sys.exit(2)


def check_choices_or_exit(argv: list[str], config_name: str, prog: str = "") -> None:
    """One-line errors for unknown config group options and renamed keys (:func:`pomrl.config.check_group_choices`;
    Hydra's own message spans several lines)."""
    try:
        check_group_choices(argv, config_name)
    except ConfigError as e:
        fail(str(e), prog)


def remove_if_empty(run_dir: Path) -> None:
    """Undo Hydra's early ``mkdir`` of the run directory (and of an empty ``runs/`` above it)."""
    for d in (run_dir, run_dir.parent):
        try:
            if d.resolve() != Path.cwd().resolve() and d.is_dir() and not any(d.iterdir()):
                d.rmdir()
        except OSError:
            return


class Tee:
    """A text stream writing to the console (stderr) and the run's log file."""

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
