"""The package is self-contained: built as a wheel and installed (not editable) into a fresh virtual environment,
every entry point works from a directory outside the repository, with the configs that ship inside the package.

How the fresh environment gets its dependencies offline and fast: ``python -m venv --without-pip`` from the base
interpreter of the running one (``sys._base_executable``), plus one ``.pth`` file in its site-packages that
lists the running interpreter's site-packages directories (torch, torchrl, hydra, numba, ...). A ``.pth`` line
only appends a directory to ``sys.path``; the ``.pth`` files inside that directory are not processed, so the
development install's editable finder (``__editable__.pomrl-*.pth``, pointing at a source tree) stays inactive,
and the new venv's own site-packages, where the wheel goes, comes first. (``venv --system-site-packages`` would
expose the base interpreter's packages, not the development venv's.) The wheel is built from a copy of
``src/``, ``pyproject.toml`` and ``README.md`` (``pip wheel --no-deps --no-build-isolation``: the running
interpreter's setuptools, no index) and installed with the running pip (``pip --python VENV/bin/python install
--no-deps --no-index``). Every command runs with ``PYTHONPATH`` unset in an empty temporary directory, and the
test checks that ``pomrl`` is imported from the new venv. Trace files come from the repository's ``tests/data``
(passed as arguments, as a user passes their own files).

A fresh install has no numba cache, so the first commands compile everything they call (on the shared 2-core
development machine, loaded by other jobs, the first ``pomrl.evaluate`` took about 13 minutes at ``nice -n 19``;
each command may take up to an hour before it counts as hung): ``slow``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 3600.0) -> subprocess.CompletedProcess:
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, f"{' '.join(map(str, cmd))} exited {p.returncode}\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p


def _last_line(text: str) -> str:
    return [line for line in text.splitlines() if line.strip()][-1]


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> dict:
    """A fresh venv with the wheel of this tree installed: {python, bin, env, work, tmp}."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "tree"
    ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.egg-info", "*.pyc")
    shutil.copytree(REPO / "src", src / "src", ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, src / name)
    wheels = tmp / "wheels"
    pip = [sys.executable, "-m", "pip"]
    quiet = ["--disable-pip-version-check", "-q"]
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    _run([*pip, "wheel", *quiet, "--no-deps", "--no-build-isolation", "--no-index", "-w", wheels, src], tmp, env)
    (wheel,) = wheels.glob("pomrl-*.whl")

    vdir = tmp / "venv"
    _run([getattr(sys, "_base_executable", sys.executable), "-m", "venv", "--without-pip", vdir], tmp, env)
    python = vdir / "bin" / "python"
    purelib = Path(
        _run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], tmp, env).stdout.strip()
    )
    deps = dict.fromkeys(sysconfig.get_path(k) for k in ("purelib", "platlib"))
    (purelib / "_pomrl_deps.pth").write_text("".join(f"{d}\n" for d in deps if Path(d) != purelib))
    _run([*pip, "--python", python, "install", *quiet, "--no-deps", "--no-index", wheel], tmp, env)

    work = tmp / "work"  # the user's directory: no repository, no src/ to import from
    work.mkdir()
    env = dict(env, PATH=f"{vdir / 'bin'}{os.pathsep}{env.get('PATH', '')}", PYTHONUNBUFFERED="1")
    return {"python": str(python), "bin": vdir / "bin", "env": env, "work": work, "tmp": tmp, "purelib": purelib}


def test_the_installed_package_runs_from_anywhere(venv):
    py, env, work, tmp = venv["python"], venv["env"], venv["work"], venv["tmp"]

    def run(*args: str, cmd: list[str] | None = None, timeout: float = 3600.0) -> subprocess.CompletedProcess:
        return _run((cmd or [py]) + list(args), work, env, timeout)

    # the package (and its configs) come from the new venv, not from the repository
    where = run("-c", "import pomrl, pomrl.config as c; print(pomrl.__file__); print(c.CONF_DIR)").stdout.split()
    assert Path(where[0]).is_relative_to(venv["purelib"]), where
    assert Path(where[1]).is_relative_to(venv["purelib"]) and (Path(where[1]) / "hydra/launcher/slurm.yaml").is_file()

    # configs: every root composes, through python -m and through the console scripts
    assert "total_frames" in run("-m", "pomrl.train", "--cfg", "job").stdout
    assert "total_frames" in run("--cfg", "job", cmd=[str(venv["bin"] / "pomrl-train")]).stdout
    assert "sweeper" in run("-m", "pomrl.train", "+experiment=fig3a", "--cfg", "hydra").stdout

    # evaluate: the contract's last line
    p = run("-m", "pomrl.evaluate", "agent=simple", "opp=static", "games=2")
    assert _last_line(p.stdout).startswith("eval: W/L/T = "), p.stdout
    # a user's own config dir adds an option to a group (and the group check sees it)
    mine = tmp / "myconf" / "opp"
    mine.mkdir(parents=True)
    (mine / "statue.yaml").write_text("name: static\n")
    p = run(
        "agent=simple",
        "opp=statue",
        "games=2",
        "--config-dir",
        str(tmp / "myconf"),
        cmd=[str(venv["bin"] / "pomrl-evaluate")],
    )
    assert "vs static, 2 games" in p.stdout and _last_line(p.stdout).startswith("eval: W/L/T = "), p.stdout
    bad = subprocess.run([py, "-m", "pomrl.evaluate", "opp=nobody"], cwd=work, env=env, capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown opponent 'nobody'" in bad.stderr and "[]" not in bad.stderr, bad.stderr

    # a tiny training run: the run directory of the contract
    run_dir = tmp / "run"
    p = run(
        "-m", "pomrl.train", "total_frames=20000", "time_limit_s=300", "workers=1", "k=0", "env.num_envs=4",
        "log_every_s=1", "eval_games=2", "progress=false", f"hydra.run.dir={run_dir}",
    )  # fmt: skip
    for name in ("config.yaml", "metrics.csv", "train.log", "last.pt", "eval.json"):
        assert (run_dir / name).is_file(), (name, sorted(os.listdir(run_dir)))
    assert _last_line(p.stderr).startswith("eval"), p.stderr[-2000:]

    # plot the run
    run("-m", "pomrl.plot", f"run={run_dir}", "metric=loss/critic", f"out={tmp / 'plot'}")  # logged every row
    assert (tmp / "plot" / "curves.png").is_file()

    # play: a short game without the terminal view, saved as a replay; the console script too
    replay = tmp / "game.jsonl.gz"
    p = run("-m", "pomrl.play", "agent=simple", "opp=static", "ascii=false", "max_steps=60", f"replay={replay}")
    assert _last_line(p.stdout).startswith("play: W/L/T = "), p.stdout
    p = run("agent=random", "opp=static", "ascii=false", "max_steps=20", cmd=[str(venv["bin"] / "pomrl-play")])
    assert _last_line(p.stdout).startswith("play: W/L/T = "), p.stdout

    # the conformance CLIs on the reference traces (and the replay just saved)
    p = run("-m", "pomrl.sim.conformance", str(DATA / "static_vs_static.jsonl.gz"), str(replay))
    line = _last_line(p.stdout)
    assert line.startswith("conformance: ") and line.endswith(" transitions match"), p.stdout
    p = run("-m", "pomrl.agents.conformance", str(DATA / "simple_agent_decisions.jsonl.gz"))
    assert _last_line(p.stdout).startswith("simple-agent replay: "), p.stdout

    # the benchmarks (quick; the training figures are left out: the tiny run above covers training)
    p = run("-m", "pomrl.bench", "--quick", "--only", "sim,agents,features,env,mcts,net")
    assert "sim_step_ns" in p.stdout and "mcts_move_ms_75" in p.stdout, p.stdout
    assert "train_frames_per_s_net_bound" in p.stdout, p.stdout
    row = next(line for line in p.stdout.splitlines() if line.startswith("simple_agent_act_us"))
    assert "Python " in row, row  # the reference figures ship with the package (pomrl/data/reference_speed.json)

    # the train group's config (pomrl.a3c.benchmark.bench_config composes and validates its runs) from the
    # installed package, without timing a training run
    code = (
        "from pomrl.a3c.benchmark import bench_config\n"
        "cfg = bench_config(5, 'k=1', 'opp=simple')\n"
        "print('composed', cfg['k'], cfg['opp']['name'], cfg['algo']['collect'])\n"
    )
    assert run("-c", code).stdout.startswith("composed 1 simple "), code

    # Gymnasium
    code = (
        "import gymnasium, pomrl.envs\n"
        "env = gymnasium.make('pomrl/MiniPommerman-v0')\n"
        "obs, info = env.reset(seed=0)\n"
        "print(type(env.unwrapped).__module__, env.step(0)[0].shape)\n"
    )
    assert "pomrl.envs.gym" in run("-c", code).stdout
