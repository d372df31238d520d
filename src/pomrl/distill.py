"""Distil a filtered policy into one that acts without the filter: ``python -m pomrl.distill teacher=RUN_DIR``.

The teacher is a network trained with the safe-action filter (``model.action_filter=safe``, e.g. ``make train``):
it wins against Static only because the filter removes the actions that the simulator proves fatal, and its own
logits on those actions are untrained. The student is the same network without the filter (optionally reading
``model.danger_planes``, :mod:`pomrl.features.danger`), initialised from the teacher, and taught by DAgger:

1. **Collect.** ``num_envs`` games against the opponent; round 0 is played by the teacher (within the filter),
   every later round by the student on a ``student_share`` of the games (its own mistakes are where it needs
   labels). Every state with an unsafe action is kept, a ``keep_quiet`` share of the others.
2. **Label.** Each kept state gets the teacher's policy restricted to the safe actions (softmax of its logits
   masked by the env's ``safe_mask``) and the mask itself.
3. **Train** on everything collected so far, ``steps_per_round`` minibatches drawn uniformly: the
   cross-entropy to the teacher's restricted policy plus a hinge that pushes every unsafe logit ``margin`` below
   the log-sum-exp of the safe ones (``sum_unsafe relu(z_a - logsumexp_safe(z) + margin)``). The cross-entropy
   alone removes unsafe mass only as fast as that mass shrinks (its gradient on an unsafe logit is the action's
   probability); the hinge keeps pushing until the margin holds.

The game reward is not used here: the teacher learned from it (with the filter), the student learns from the
teacher and the filter's labels, and at the end **acts with no filter** (its checkpoint says
``model.action_filter: none``). The run directory holds ``config.yaml``, ``metrics.csv`` (one row per round, and
the final evaluation's row with an empty ``round``),
``distill.log``, ``last.pt`` (every round) and ``final.pt`` (shipped-model format), and ``eval.json`` (the same
protocol as training's: ``eval_games`` games against the opponent, ``eval_seed``, each of ``eval_modes``), whose
last line is the ``eval:`` contract line; ``python -m pomrl.evaluate agent=checkpoint ckpt=RUN_DIR opp=...`` plays
the same games. Exit status: 0 done, 2 bad configuration or teacher (one line on stderr, nothing written).
"""

from __future__ import annotations

import csv
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import hydra
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from .cli import Tee, check_choices_or_exit, fail, remove_if_empty
from .config import CONF_DIR
from .objectives.a3c import distill_loss

METRICS = (
    "round",
    "wall_s",
    "frames",
    "states",
    "student_share",
    "collect_reward",
    "collect_suicide",
    "ce",
    "hinge",
    "unsafe_mass",
    "updates",
    "eval_reward",
    "eval_suicide",
)


def check_config(cfg: dict[str, Any]) -> None:
    """One-line ValueErrors for impossible values (before anything is written)."""
    if not cfg.get("teacher"):
        raise ValueError(
            "teacher=<run dir or checkpoint> is required (a policy trained with model.action_filter=safe), "
            "or teacher=mcts"
        )
    for key, lo in (("rounds", 1), ("states_per_round", 1), ("steps_per_round", 1), ("batch_size", 1), ("num_envs", 1)):
        v = cfg.get(key)
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ValueError(f"{key} must be an integer >= {lo}, got {v!r}")
    for key in ("eval_games", "round_eval_games", "seed", "eval_seed"):
        v = cfg.get(key)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ValueError(f"{key} must be an integer >= 0, got {v!r}")
    for key, lo, hi in (("student_share", 0.0, 1.0), ("keep_quiet", 0.0, 1.0)):
        v = cfg.get(key)
        if isinstance(v, bool) or not isinstance(v, int | float) or not lo <= v <= hi:
            raise ValueError(f"{key} must be a number in [{lo}, {hi}], got {v!r}")
    for key in ("lr", "margin", "time_limit_s"):
        v = cfg.get(key)
        if isinstance(v, bool) or not isinstance(v, int | float) or v < 0 or (key == "lr" and v == 0):
            raise ValueError(f"{key} must be a number {'> 0' if key == 'lr' else '>= 0'}, got {v!r}")
    if cfg.get("teacher") == MCTS_TEACHER:
        check_search_teacher(cfg)
    modes = cfg.get("eval_modes")
    if not isinstance(modes, list) or not modes or any(m not in ("greedy", "sample") for m in modes):
        raise ValueError(f"eval_modes must be a non-empty list of greedy | sample, got {modes!r}")


MCTS_TEACHER = "mcts"
TARGETS = ("action", "visits")


def check_search_teacher(cfg: dict[str, Any]) -> None:
    """``teacher=mcts``: one-line ValueErrors for the ``demo`` section and the opponent it needs."""
    from .mcts.uct import OPPONENT_MODELS, check_params

    demo = cfg.get("demo") or {}
    check_params(demo.get("rollouts"), demo.get("depth"), demo.get("c"))
    model = demo.get("opponent_model")
    if model not in OPPONENT_MODELS or model == "learned":
        choices = sorted(m for m in OPPONENT_MODELS if m != "learned")
        raise ValueError(f"demo.opponent_model must be one of {choices} for teacher=mcts, got {model!r}")
    if demo.get("action_filter") not in ("none", "safe"):
        raise ValueError(f"demo.action_filter must be none | safe, got {demo.get('action_filter')!r}")
    if demo.get("target") not in TARGETS:
        raise ValueError(f"demo.target must be one of {list(TARGETS)}, got {demo.get('target')!r}")
    threads = demo.get("threads")
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"demo.threads must be an integer >= 1, got {threads!r}")
    if not cfg.get("opp"):
        raise ValueError("teacher=mcts needs opp=<opponent> (a search teacher has no run to read its opponent from)")


class SearchTeacher:
    """``teacher=mcts``: a UCT player (:class:`pomrl.mcts.uct.UCTSearch` with ``demo``'s rollouts, depth, c,
    opponent model and root filter) whose searched move labels a state. Each of the ``num_envs`` game slots owns
    a search stream (seeded from ``seed``), and ``demo.threads`` searchers of their own split the rows of a
    call between them in threads (the search releases the GIL); so the labels do not depend on the thread count.
    ``label`` returns the moves and the targets: the move one-hot (``demo.target=action``, the paper's chosen
    action target) or the root's visit distribution (``visits``)."""

    def __init__(self, demo: dict[str, Any], tie_mode: str, num_envs: int, seed: int) -> None:
        from concurrent.futures import ThreadPoolExecutor

        from .mcts.uct import UCTSearch
        from .sim.rng import make_rngs

        kwargs = {"rollouts": int(demo["rollouts"]), "depth": int(demo["depth"]), "c": float(demo["c"])}
        kwargs.update(tie_mode=tie_mode, opponent=demo["opponent_model"], action_filter=demo["action_filter"])
        self.searchers = [UCTSearch(**kwargs) for _ in range(int(demo["threads"]))]
        self.rngs = make_rngs(seed, num_envs)  # [num_envs, 1]: slot b's stream
        self.target = demo["target"]
        self.pool = ThreadPoolExecutor(len(self.searchers)) if len(self.searchers) > 1 else None

    def label(self, states: np.ndarray, seats: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Search the games ``rows`` (sorted slot indices) of ``states`` / ``seats``: ``(moves [n] int64,
        targets [n, 6] float32)``."""
        moves = np.zeros(rows.size, dtype=np.int64)
        targets = np.zeros((rows.size, 6), dtype=np.float32)

        def run(searcher, part: np.ndarray) -> None:
            slots = rows[part]
            rngs = self.rngs[slots]  # a copy, advanced by the search, then written back
            out = searcher.search(states[slots], seats[slots], rngs=rngs)
            self.rngs[slots] = rngs
            moves[part] = out.action
            if self.target == "action":
                targets[part, out.action] = 1.0
            else:
                targets[part] = out.visits / out.visits.sum(-1, keepdims=True)

        parts = [p for p in np.array_split(np.arange(rows.size), len(self.searchers)) if p.size]
        if self.pool is None or len(parts) < 2:
            for part in parts:
                run(self.searchers[0], part)
        else:
            list(self.pool.map(run, self.searchers[: len(parts)], parts))  # list(): re-raise a thread's error
        return moves, targets


def load_teacher(path: str) -> tuple[torch.nn.Module, dict[str, Any], str]:
    """The teacher network, its model config and its opponent's name, from a run directory or checkpoint."""
    from .checkpoint import KINDS, find_checkpoint, load_checkpoint
    from .models import make_actor_critic

    data = load_checkpoint(find_checkpoint(path), kinds=tuple(KINDS))
    model_cfg = dict(data["config"].get("model", {}))
    if model_cfg.get("danger_planes", 0):
        raise ValueError(f"teacher {path}: reads danger planes; a teacher must read the env's 28 planes")
    model = make_actor_critic(model_cfg)
    model.load_state_dict(data["model"])
    opp = (data["config"].get("opp") or {}).get("name")
    return model.eval(), model_cfg, opp


def make_student(teacher: torch.nn.Module, teacher_cfg: dict[str, Any], danger_planes: int):
    """The student: the teacher's network without a filter, action mask or safety net, reading ``danger_planes``
    more planes, initialised from the teacher (the first conv layer's weights on the new planes start at zero, so
    the student starts as the teacher's unfiltered policy). Returns ``(model, model_cfg)``."""
    from .models import make_actor_critic

    cfg = {**teacher_cfg, "action_filter": "none", "masked_actions": False, "safety_net": False}
    cfg["danger_planes"] = int(danger_planes)
    student = make_actor_critic(cfg)
    theirs = teacher.state_dict()
    state = student.state_dict()
    for key, value in state.items():
        t = theirs[key]
        if t.shape == value.shape:
            state[key] = t.clone()
        else:  # the first conv layer: [out, 28 + K, kh, kw] from [out, 28, kh, kw]
            state[key] = torch.zeros_like(value)
            state[key][:, : t.shape[1]] = t
    student.load_state_dict(state)
    return student, cfg


def initial_student(cfg: dict[str, Any], teacher: tuple | None, danger_planes: int, init: tuple | None = None):
    """The student's first weights, ``(model, model_cfg)``: :func:`make_student` of the network ``init`` names
    (a run directory or checkpoint; ``init``: its :func:`load_teacher` result when the caller has read it already),
    else of the network teacher ``(model, model_cfg)``; a fresh paper network (reading ``danger_planes`` more
    planes) for a search teacher (``teacher`` None) without ``init``."""
    from .models import make_actor_critic
    from .models.actor_critic import model_options

    if cfg.get("init"):
        net, net_cfg, _ = init if init is not None else load_teacher(cfg["init"])
        return make_student(net, net_cfg, danger_planes)
    if teacher is None:
        model_cfg = model_options({"danger_planes": int(danger_planes)})
        return make_actor_critic(model_cfg), model_cfg
    return make_student(*teacher, danger_planes)


def policy_logits(model: torch.nn.Module, obs: torch.Tensor) -> torch.Tensor:
    """The policy head's unmasked logits of ``model`` (a :func:`pomrl.models.make_actor_critic`) on ``obs``."""
    trunk = model.module[0].module
    head = model.get_policy_head().module[0].module
    return head(trunk(obs))


class DaggerGames:
    """``num_envs`` games against ``opp`` (:mod:`pomrl.envs.games`, with the env's ``safe_mask``) and the
    growing dataset of kept states: observations (float16, the student's planes), safe masks and the teacher's
    restricted policies, preallocated for ``capacity`` states."""

    def __init__(self, cfg: dict[str, Any], opp: str, danger_planes: int, capacity: int) -> None:
        from .envs.games import make_games, reset_games
        from .features.planes import NUM_PLANES

        seed = int(np.random.SeedSequence(int(cfg["seed"]), spawn_key=(7,)).generate_state(1, np.uint64)[0] >> 1)
        env = cfg["env"]
        self.g = make_games(
            int(cfg["num_envs"]), opp, env.get("start_mode", "random_corners"), env.get("tie_mode", "paper"),
            seed=seed, safe_mask=True,
        )  # fmt: skip
        self.k = int(danger_planes)
        self.out = reset_games(self.g)
        planes = NUM_PLANES + self.k
        self.obs = np.zeros((capacity, planes, 8, 8), dtype=np.float16)
        self.safe = np.zeros((capacity, 6), dtype=np.bool_)
        self.target = np.zeros((capacity, 6), dtype=np.float32)
        self.size = 0
        self.frames = 0
        self.torch_rng = torch.Generator().manual_seed(seed)  # the actions' draws

    def observation(self) -> np.ndarray:
        """The student's planes of the current states: the env's 28 and the danger planes."""
        from .features.danger import with_danger_planes

        return with_danger_planes(self.out.obs, self.out.state, self.k)

    def collect(self, n, teacher, student, student_share, keep_quiet, rng, deadline=float("inf")) -> dict[str, float]:
        """Play until ``n`` more states are kept (or the buffer is full, or the monotonic clock passes
        ``deadline``); returns the finished games' mean reward and suicide rate among those the student played
        (NaN when it played none)."""
        from .envs.games import step_restart_games
        from .features.planes import NUM_PLANES

        B = self.g.num_envs
        by_student = rng.random(B) < student_share
        rewards, suicides = [], []
        stop = min(self.size + n, self.obs.shape[0])
        while self.size < stop and time.monotonic() < deadline:
            obs = self.observation()
            safe = self.out.safe_mask.copy()
            if isinstance(teacher, SearchTeacher):
                actions, keep, target = self._search_step(obs, safe, teacher, student, by_student, keep_quiet, rng)
                keep, target = keep[: stop - self.size], target[: stop - self.size]
            else:
                with torch.no_grad():
                    x = torch.from_numpy(obs)
                    mask = torch.from_numpy(safe)
                    logits = policy_logits(teacher, x[:, :NUM_PLANES])
                    target = torch.softmax(logits.masked_fill(~mask, -torch.inf), -1)
                    probs = target.clone()
                    if by_student.any():
                        rows = torch.from_numpy(np.flatnonzero(by_student))
                        probs[rows] = torch.softmax(policy_logits(student, x[rows]), -1)
                actions = torch.multinomial(probs, 1, generator=self.torch_rng).squeeze(-1).numpy().astype(np.int64)
                keep = np.flatnonzero((~safe).any(-1) | (rng.random(B) < keep_quiet))[: stop - self.size]
                target = target.numpy()[keep]
            j = slice(self.size, self.size + keep.size)
            self.obs[j], self.safe[j], self.target[j] = obs[keep], safe[keep], target
            self.size += keep.size
            self.frames += B
            out = step_restart_games(self.g, actions)  # a finished game starts again: every state has a move
            done = out.done[:, 0]
            if done.any():
                played = done & by_student
                rewards += out.ep_reward[played, 0].tolist()
                suicides += out.suicide[played, 0].tolist()
                by_student[done] = rng.random(int(done.sum())) < student_share
            self.out = out
        return {"collect_reward": _mean(rewards), "collect_suicide": _mean(suicides)}

    def _search_step(self, obs, safe, teacher: SearchTeacher, student, by_student, keep_quiet, rng):
        """One step's ``(actions [B], kept rows, their targets)`` with a search teacher: the teacher searches the
        games it plays (and plays its move there) and the kept states of the student's games (a state with an
        unsafe action always, a ``keep_quiet`` share of the others); the student samples from its policy. Every
        state the teacher searched is kept: its label is paid for."""
        B = self.g.num_envs
        keep = np.flatnonzero((~safe).any(-1) | (rng.random(B) < keep_quiet) | ~by_student)
        moves, target = teacher.label(self.out.state, self.out.seat, keep)
        actions = np.zeros(B, dtype=np.int64)
        actions[keep] = moves
        mine = np.flatnonzero(by_student)
        if mine.size:
            with torch.no_grad():
                probs = torch.softmax(policy_logits(student, torch.from_numpy(obs[mine])), -1)
            actions[mine] = torch.multinomial(probs, 1, generator=self.torch_rng).squeeze(-1).numpy()
        return actions, keep, target


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def train_round(student, optimizer, games: DaggerGames, cfg, deadline: float, gen) -> dict[str, float]:
    """``steps_per_round`` optimiser steps on minibatches of ``batch_size`` states drawn uniformly (by ``gen``)
    from everything collected; stops at ``deadline`` (monotonic seconds). Returns the round's mean ce, hinge and
    unsafe mass and its number of updates."""
    bs = int(cfg["batch_size"])
    sums, updates = np.zeros(3), 0
    student.train()
    for _ in range(int(cfg["steps_per_round"])):
        if time.monotonic() > deadline:
            break
        idx = np.sort(torch.randint(games.size, (bs,), generator=gen).numpy())
        x = torch.from_numpy(games.obs[idx]).float()
        safe, target = torch.from_numpy(games.safe[idx]), torch.from_numpy(games.target[idx])
        loss, ce, hinge, unsafe = distill_loss(policy_logits(student, x), target, safe, float(cfg["margin"]))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        sums += (ce.item(), hinge.item(), unsafe.item())
        updates += 1
    student.eval()
    ce, hinge, unsafe = (sums / max(updates, 1)).tolist()
    return {"ce": round(ce, 5), "hinge": round(hinge, 5), "unsafe_mass": round(unsafe, 6), "updates": updates}


def evaluate_student(student, model_cfg, cfg, opp, modes, games, run_dir: Path | None) -> dict[str, Any]:
    """The training protocol's evaluation (:func:`pomrl.a3c.runner.run_evaluation`) of the student's weights."""
    from .a3c.runner import run_evaluation

    ecfg = {
        "eval_games": games,
        "eval_seed": cfg["eval_seed"],
        "eval_modes": modes,
        "opp": {"name": opp},
        "env": cfg["env"],
        "eval_action_filter": None,
        "model": model_cfg,
    }
    entry = run_evaluation(ecfg, student.state_dict(), lambda: False, run_dir)
    assert entry is not None
    return entry


def save_student(path: Path, student, cfg, model_cfg, counters) -> None:
    """The student as a shipped-model checkpoint (kind ``model``): ``load_policy`` and ``pomrl.evaluate`` read it."""
    from .checkpoint import save_checkpoint

    config = {**cfg, "model": model_cfg, "opp": {"name": cfg["opp"]}}
    save_checkpoint(path, {"kind": "model", "model": student.state_dict(), "counters": counters, "config": config})


def run_distillation(cfg: dict[str, Any], run_dir: Path, log, teacher=None, init=None) -> dict[str, Any] | None:
    """Collect, label and train for ``rounds`` rounds (module docstring); returns the final evaluation entry.
    ``teacher`` and ``init``: :func:`load_teacher`'s results for the teacher network and for ``cfg["init"]`` when
    the caller has read them already (else they are read here)."""
    from .agents.arena import last_line
    from .checkpoint import FINAL, LAST

    t0 = time.monotonic()
    deadline = t0 + float(cfg["time_limit_s"]) if cfg["time_limit_s"] else float("inf")
    torch.manual_seed(int(cfg["seed"]))
    rng = np.random.default_rng(int(cfg["seed"]))
    gen = torch.Generator().manual_seed(int(cfg["seed"]))
    k = int(cfg["model"]["danger_planes"])
    if cfg["teacher"] == MCTS_TEACHER:
        search_seed = int(np.random.SeedSequence(int(cfg["seed"]), spawn_key=(8,)).generate_state(1)[0])
        teacher = SearchTeacher(cfg["demo"], cfg["env"].get("tie_mode", "paper"), int(cfg["num_envs"]), search_seed)
        student, model_cfg = initial_student(cfg, None, k, init)
    else:
        teacher, teacher_cfg, _ = teacher if teacher is not None else load_teacher(cfg["teacher"])
        student, model_cfg = initial_student(cfg, (teacher, teacher_cfg), k, init)
    optimizer = torch.optim.Adam(student.parameters(), lr=float(cfg["lr"]))
    games = DaggerGames(cfg, cfg["opp"], k, capacity=int(cfg["rounds"]) * int(cfg["states_per_round"]))
    updates = 0
    counters = {"frames": 0, "updates": 0, "wall_s": 0.0, "rounds": 0}
    with open(run_dir / "metrics.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=METRICS)
        writer.writeheader()
        for r in range(int(cfg["rounds"])):
            if time.monotonic() > deadline:
                break
            share = 0.0 if r == 0 else float(cfg["student_share"])
            row: dict[str, Any] = {"round": r, "student_share": share}
            row.update(
                games.collect(int(cfg["states_per_round"]), teacher, student, share, cfg["keep_quiet"], rng, deadline)
            )
            if time.monotonic() > deadline:  # the time ran out while collecting: this round does not train
                break
            row.update(train_round(student, optimizer, games, cfg, deadline, gen))
            updates += row["updates"]
            row.update(updates=updates, frames=games.frames, states=games.size, wall_s=round(time.monotonic() - t0, 1))
            if cfg["round_eval_games"]:  # the learning curve: the first eval mode, on games of seed eval_seed + 1
                rcfg = {**cfg, "eval_seed": int(cfg["eval_seed"]) + 1}
                mode = cfg["eval_modes"][0]
                s = evaluate_student(student, model_cfg, rcfg, cfg["opp"], [mode], cfg["round_eval_games"], None)[mode]
                row.update(eval_reward=s["mean_reward"], eval_suicide=s["suicides"] / s["games"])
            counters = {"frames": games.frames, "updates": updates, "wall_s": row["wall_s"], "rounds": r + 1}
            save_student(run_dir / LAST, student, cfg, model_cfg, counters)
            writer.writerow({key: row.get(key, "") for key in METRICS})
            f.flush()
            print(
                f"round {r}: {games.size:,} states, ce {row['ce']:.3f} hinge {row['hinge']:.3f} "
                f"unsafe mass {row['unsafe_mass']:.4f}, student games reward {row['collect_reward']:.2f} "
                f"suicide {row['collect_suicide']:.2f}"
                + (f", eval reward {row['eval_reward']:.2f}" if "eval_reward" in row else "")
                + f", {row['wall_s']:.0f} s",
                file=log,
                flush=True,
            )
        save_student(run_dir / FINAL, student, cfg, model_cfg, counters)
        if not cfg["eval_games"]:
            return None
        modes = list(cfg["eval_modes"])
        entry = evaluate_student(student, model_cfg, cfg, cfg["opp"], modes, cfg["eval_games"], run_dir)
        first = entry[entry["modes"][0]]
        row = {"round": "", "wall_s": round(time.monotonic() - t0, 1), "frames": counters["frames"]}
        row.update(states=games.size, updates=updates, eval_reward=first["mean_reward"])
        writer.writerow({**row, "eval_suicide": first["suicides"] / first["games"]})
    entry.update(frames=counters["frames"], updates=updates, wall_s=round(time.monotonic() - t0, 1))
    (run_dir / "eval.json").write_text(json.dumps(entry, indent=1))
    for m in entry["modes"][1:]:
        print(last_line(entry[m], f"eval ({m})"), file=log, flush=True)
    print(last_line(first, "eval"), file=log, flush=True)
    return entry


@hydra.main(config_path=str(CONF_DIR), config_name="distill", version_base="1.3")
def hydra_main(dcfg: DictConfig) -> None:
    """The Hydra task: validate (and read the teacher), then distil in the run directory."""
    from hydra.core.hydra_config import HydraConfig

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        cfg = OmegaConf.to_container(dcfg, resolve=True)
        cfg["opp"] = (cfg.get("opp") or {}).get("name")  # the opp group's choice, by name (None: not given)
        check_config(cfg)
        from .models.actor_critic import model_options

        model_options({"danger_planes": cfg["model"]["danger_planes"]})
        teacher = init = None
        if cfg["teacher"] != MCTS_TEACHER:
            teacher = load_teacher(cfg["teacher"])  # read once: validated here, used by run_distillation
            cfg["opp"] = cfg.get("opp") or teacher[2] or "static"
        if cfg.get("init"):
            init = load_teacher(cfg["init"])  # the student's first weights (28 planes), read once as the teacher is
        from .agents import opponent_id

        opponent_id(cfg["opp"])
    except Exception as e:
        remove_if_empty(run_dir)  # undo Hydra's early mkdir: a bad config writes nothing
        fail(e, "pomrl.distill")
    cmd = shlex.join(["python", "-m", "pomrl.distill", *HydraConfig.get().overrides.task])
    header = f"# pomrl.distill config (resolved); command: {cmd}\n"
    (run_dir / "config.yaml").write_text(header + OmegaConf.to_yaml(cfg))
    with open(run_dir / "distill.log", "a") as f:
        stream = Tee(sys.stderr, f)
        print(f"pomrl.distill: teacher {cfg['teacher']} vs {cfg['opp']}; run dir {run_dir}", file=stream, flush=True)
        run_distillation(cfg, run_dir, stream, teacher, init)


def main() -> None:
    """Command-line entry: the group-choice check, then Hydra."""
    check_choices_or_exit(sys.argv[1:], "distill", prog="pomrl.distill")
    hydra_main()


if __name__ == "__main__":
    main()
