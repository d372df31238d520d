"""Validation of the train config (before any process starts or any file is written) and resume checks."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..models import model_options
from ..objectives import loss_options
from .demo_replay import replay_options

#: keys a resumed run may change (budgets, reporting, and how the same gradients are computed); every other key
#: must match the run's
RESUME_MUTABLE = {
    "total_frames",
    "time_limit_s",
    "resume",
    "log_every_s",
    "checkpoint_every_s",
    "progress",
    "logger",
    "stats_window",
    "eval_games",
    "eval_every_s",
    "eval_seed",
    "eval_modes",
    "eval_action_filter",
    "eval_head",
    "eval_select",
    "eval_select_seed",
    "allow_oversubscribe",
    "algo.reuse_acting_graph",
    "algo.collect",
}
#: per group, the keys added after runs were saved, at the values that meant what an older run did
#: (upgrade_saved_config)
KEYS_ADDED = {
    "algo": {
        "reuse_acting_graph": False,
        "critic_warmup_frames": 0,
        "safety_start_frames": 0,
        "safety_detach_safe": False,
        "student_coeff": 0.0,
        "student_margin": 10.0,
    },
    "demo": {"planner": "uct", "tie_break": "first"},
    "model": {"critic": "shared", "student_head": False, "student_trunk": "shared"},
}
ALGOS = ("a3c", "pi_a3c")
DEMOS = ("mcts", "none")
COLLECT_MODES = ("loop", "collector")
LOGGERS = ("csv", "tensorboard")


def _int(cfg: Mapping, key: str, lo: int, what: str) -> int:
    v = cfg.get(key)
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"{what}{key} must be an integer, got {v!r}")
    if v < lo:
        raise ValueError(f"{what}{key} must be >= {lo}, got {v}")
    return v


def _num(cfg: Mapping, key: str, lo: float, what: str, strict: bool = False) -> float:
    v = cfg.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ValueError(f"{what}{key} must be a finite number, got {v!r}")
    if v < lo or (strict and v == lo):
        raise ValueError(f"{what}{key} must be {'>' if strict else '>='} {lo}, got {v}")
    return float(v)


def filter_leak_options(algo: Mapping[str, Any]) -> tuple[float, int, int]:
    """``algo.filter_leak`` (in [0, 1]), ``filter_leak_start`` and ``filter_leak_frames`` (integers >= 0), validated
    (missing keys: off)."""
    leak = {k: algo.get(k, 0) for k in ("filter_leak", "filter_leak_start", "filter_leak_frames")}
    _num(leak, "filter_leak", 0.0, "algo.")
    if leak["filter_leak"] > 1:
        raise ValueError(f"algo.filter_leak must be in [0, 1], got {leak['filter_leak']}")
    start, ramp = _int(leak, "filter_leak_start", 0, "algo."), _int(leak, "filter_leak_frames", 0, "algo.")
    return float(leak["filter_leak"]), start, ramp


def filter_leak_at(frames: int, leak: float, start: int, ramp: int) -> float:
    """The filter leak after ``frames`` global frames: 0 before ``start``, then linear up to ``leak`` over
    ``ramp`` frames (a step at ``start`` when ``ramp`` is 0)."""
    if leak <= 0 or frames < start:
        return 0.0
    return leak if ramp <= 0 else leak * min(1.0, (frames - start) / ramp)


#: resident memory of one worker process in GB: VmRSS (/proc/<pid>/status) of running workers measured 0.52 GB
#: (plain A3C, 32 games; 0.32 GB of it anonymous, Pss 0.35 GB) and 0.62 GB (a demonstrator with 4 games; 0.44 GB
#: anonymous, Pss 0.47 GB); the rest is torch's shared libraries, counted in every process's RSS
WORKER_RSS_GB = 0.5


def total_memory_bytes() -> int | None:
    """This machine's memory in bytes: ``MemTotal`` of /proc/meminfo (else ``os.sysconf``), capped by a cgroup v2
    ``memory.max`` when one is set; None when none of these can be read."""
    import os

    total = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal:"):
                    total = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        total = None
    if total is None:
        try:
            total = int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
        except (AttributeError, ValueError, OSError):
            total = None
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            limit = f.read().strip()
        if limit.isdigit():
            total = min(total, int(limit)) if total else int(limit)
    except OSError:
        pass
    return total


def check_worker_memory(cfg: Mapping[str, Any], total_bytes: int | None = None) -> None:
    """Refuse a worker count whose estimated resident memory (``workers * WORKER_RSS_GB``) exceeds this machine's
    memory (:func:`total_memory_bytes`, or ``total_bytes``), unless ``allow_oversubscribe`` is true; ValueError
    with one line naming the estimate. Unknown memory: no check."""
    if cfg.get("allow_oversubscribe", False) is True:
        return
    total = total_memory_bytes() if total_bytes is None else total_bytes
    if not total:
        return
    workers = int(cfg["workers"])
    need_gb, total_gb = workers * WORKER_RSS_GB, total / 2**30
    if need_gb > total_gb:
        raise ValueError(
            f"{workers} workers need ~{need_gb:.0f} GB resident (~{WORKER_RSS_GB:g} GB each), more than this "
            f"machine's {total_gb:.1f} GB; set allow_oversubscribe=true to start anyway"
        )


def validate_train_config(cfg: Mapping[str, Any]) -> None:
    """Check a resolved train config (a plain mapping); ValueError with one line naming the problem."""
    from ..agents import OPPONENTS
    from ..sim.constants import START_MODES, TIE_MODES

    for group in ("env", "opp", "demo", "algo", "model", "logger"):
        if not isinstance(cfg.get(group), Mapping):
            raise ValueError(f"config group {group!r} is missing")
    workers = _int(cfg, "workers", 1, "")
    k = _int(cfg, "k", 0, "")
    if k > workers:
        raise ValueError(f"k={k} demonstrators but only workers={workers}: k must be <= workers")
    if cfg.get("allow_oversubscribe", False) not in (True, False):
        raise ValueError(f"allow_oversubscribe must be true | false, got {cfg.get('allow_oversubscribe')!r}")
    check_worker_memory(cfg)
    _int(cfg, "rollouts", 1, "")
    _int(cfg, "seed", 0, "")
    frames = _int(cfg, "total_frames", 0, "")
    limit = _num(cfg, "time_limit_s", 0.0, "")
    if frames == 0 and limit == 0:
        raise ValueError("no budget: set total_frames > 0 or time_limit_s > 0")
    _num(cfg, "log_every_s", 0.0, "", strict=True)
    _num(cfg, "checkpoint_every_s", 0.0, "", strict=True)
    _int(cfg, "stats_window", 1, "")
    if cfg.get("progress") not in ("auto", True, False):
        raise ValueError(f"progress must be auto | true | false, got {cfg.get('progress')!r}")
    _check_eval(cfg)
    if cfg.get("start_method", "spawn") not in ("spawn", "fork", "forkserver"):
        raise ValueError(f"start_method must be spawn | fork | forkserver, got {cfg.get('start_method')!r}")

    opp = cfg["opp"].get("name")
    if opp not in OPPONENTS:
        raise ValueError(f"unknown opponent {opp!r}; expected one of {sorted(OPPONENTS)}")
    env = cfg["env"]
    _int(env, "num_envs", 1, "env.")
    if env.get("start_mode") not in START_MODES:
        raise ValueError(f"env.start_mode must be one of {sorted(START_MODES)}, got {env.get('start_mode')!r}")
    if env.get("tie_mode") not in TIE_MODES:
        raise ValueError(f"env.tie_mode must be one of {sorted(TIE_MODES)}, got {env.get('tie_mode')!r}")
    if env.get("learner_seat") not in ("random", 0, 1):
        raise ValueError(f"env.learner_seat must be random | 0 | 1, got {env.get('learner_seat')!r}")

    demo = cfg["demo"]
    if demo.get("name") not in DEMOS:
        raise ValueError(f"unknown demonstrator {demo.get('name')!r}; expected one of {list(DEMOS)}")
    _int(demo, "rollouts", 1, "demo.")
    _int(demo, "depth", 1, "demo.")
    _num(demo, "c", 0.0, "demo.")
    _check_research_options(cfg, k)
    algo = cfg["algo"]
    if algo.get("name") not in ALGOS:
        raise ValueError(f"unknown algo {algo.get('name')!r}; expected one of {list(ALGOS)}")
    if k > 0 and demo["name"] == "none":
        raise ValueError(f"k={k} demonstrators need a demonstrator: use demo=mcts (or k=0 for plain A3C)")
    if k > 0 and algo["name"] == "a3c":
        raise ValueError(f"algo=a3c has no demonstrators but k={k}: use k=0 (or algo=pi_a3c)")
    loss_options(algo)  # includes algo.imitation_target / imitation_temperature
    if replay_options(algo)["demo_replay"] > 0 and k == 0:
        raise ValueError(f"algo.demo_replay={algo['demo_replay']} replays demonstrations but k=0: use k >= 1")
    _int(algo, "t_max", 1, "algo.")
    share = algo.get("demo_share", 0.0)
    if isinstance(share, bool) or not isinstance(share, int | float) or not 0.0 <= share < 1.0:
        raise ValueError(f"algo.demo_share must be a number in [0, 1), got {share!r}")
    leak = filter_leak_options(algo)
    if leak[0] > 0 and cfg["model"].get("action_filter", "none") != "safe":
        raise ValueError(f"algo.filter_leak={leak[0]} opens the safe-action filter: it needs model.action_filter=safe")
    _num(algo, "lr", 0.0, "algo.", strict=True)
    _num(algo, "adam_eps", 0.0, "algo.", strict=True)
    _num(algo, "weight_decay", 0.0, "algo.")
    if algo.get("max_grad_norm") is not None:
        _num(algo, "max_grad_norm", 0.0, "algo.", strict=True)
    if "rollout" in algo:
        raise ValueError("algo.rollout is now algo.collect (loop | collector)")
    if algo.get("collect") not in COLLECT_MODES:
        raise ValueError(f"algo.collect must be one of {list(COLLECT_MODES)}, got {algo.get('collect')!r}")
    _int(algo, "critic_warmup_frames", 0, "algo.")
    _int(algo, "safety_start_frames", 0, "algo.")
    if algo["safety_start_frames"] > 0 and not float(algo.get("safety_coeff", 0) or 0) > 0:
        raise ValueError("algo.safety_start_frames > 0 delays the safety term: it needs algo.safety_coeff > 0")
    if float(algo.get("student_coeff", 0) or 0) > 0 and not cfg["model"].get("student_head", False):
        raise ValueError("algo.student_coeff > 0 trains the student head: it needs model.student_head=true")
    reuse = algo.get("reuse_acting_graph", False)
    if not isinstance(reuse, bool):
        raise ValueError(f"algo.reuse_acting_graph must be true | false, got {reuse!r}")
    _check_model(cfg["model"])
    _check_danger_planes(cfg)
    _check_init_key(cfg)

    backend = cfg["logger"].get("backend")
    if backend not in LOGGERS:
        raise ValueError(f"unknown logger {backend!r}; expected one of {list(LOGGERS)}")
    if backend == "tensorboard":
        try:
            import tensorboard  # noqa: F401
        except ImportError:
            raise ValueError(
                "logger=tensorboard needs the tensorboard package (pip install 'pomrl[tensorboard]')"
            ) from None


def _check_eval(cfg: Mapping[str, Any]) -> None:
    """The evaluation keys: ``eval_games`` >= 0, ``eval_every_s`` >= 0, ``eval_seed`` >= 0, ``eval_modes`` a
    non-empty list of distinct greedy | sample, ``eval_action_filter`` null (the model's own) | none | safe |
    learned, ``eval_head`` policy | student (a student head needs ``model.student_head``; missing keys: no
    evaluation)."""
    if cfg.get("eval_games") is None:
        return
    _int(cfg, "eval_games", 0, "")
    _num(cfg, "eval_every_s", 0.0, "")
    _int(cfg, "eval_seed", 0, "")
    modes = cfg.get("eval_modes")
    if not isinstance(modes, list | tuple) or not modes or len(set(modes)) != len(modes):
        raise ValueError(f"eval_modes must be a non-empty list of distinct greedy | sample, got {modes!r}")
    for m in modes:
        if m not in ("greedy", "sample"):
            raise ValueError(f"eval_modes: unknown policy mode {m!r}; expected greedy | sample")
    from ..models.actor_critic import ACTION_FILTERS

    action_filter = cfg.get("eval_action_filter")
    if action_filter is not None and action_filter not in ACTION_FILTERS:
        raise ValueError(f"eval_action_filter must be null | {' | '.join(ACTION_FILTERS)}, got {action_filter!r}")
    if action_filter == "learned" and not cfg.get("model", {}).get("safety_net", False):
        raise ValueError("eval_action_filter=learned needs model.safety_net=true (and algo.safety_net_coeff > 0)")
    from ..models.actor_critic import HEADS

    head = cfg.get("eval_head", "policy")
    if head not in HEADS:
        raise ValueError(f"eval_head must be {' | '.join(HEADS)}, got {head!r}")
    if head == "student" and not cfg.get("model", {}).get("student_head", False):
        raise ValueError("eval_head=student needs model.student_head=true (and algo.student_coeff > 0)")
    _check_select(cfg)


def _check_select(cfg: Mapping[str, Any]) -> None:
    """``eval_select`` none | a mode of ``eval_modes``, and then periodic evaluations to choose from
    (``eval_every_s`` > 0, ``eval_games`` > 0) on boards of their own (``eval_select_seed`` >= 0, not
    ``eval_seed``)."""
    select = cfg.get("eval_select") or "none"
    if select == "none":
        return
    if select not in ("greedy", "sample"):
        raise ValueError(f"eval_select must be none | greedy | sample, got {select!r}")
    if select not in cfg["eval_modes"]:
        raise ValueError(f"eval_select={select} is not one of eval_modes {list(cfg['eval_modes'])}")
    if not cfg["eval_games"] or not cfg["eval_every_s"]:
        raise ValueError(
            f"eval_select={select} chooses among the periodic evaluations: needs eval_every_s > 0 and eval_games > 0"
        )
    if _int(cfg, "eval_select_seed", 0, "") == cfg["eval_seed"]:
        raise ValueError(
            f"eval_select_seed={cfg['eval_select_seed']} is eval_seed: the boards that choose best.pt must not be "
            "the ones that report it"
        )


def _check_model(model: Mapping[str, Any]) -> None:
    """The model options (:func:`pomrl.models.model_options`) that training can build: not ``action_filter:
    learned`` (an acting filter)."""
    opts = model_options(model)
    if opts["action_filter"] == "learned":
        raise ValueError(
            "model.action_filter=learned is an acting filter (evaluation, play): train with model.action_filter="
            "safe or none, model.safety_net=true and algo.safety_net_coeff > 0, and evaluate with "
            "eval_action_filter=learned"
        )


def _check_danger_planes(cfg: Mapping[str, Any]) -> None:
    """``env.danger_planes`` (the planes the training env emits after the 28; missing: the model's) must be the
    model's ``model.danger_planes`` (the network reads 28 + K planes)."""
    k = model_options(cfg["model"])["danger_planes"]
    env_k = cfg["env"].get("danger_planes", k)
    if env_k != k:
        raise ValueError(
            f"env.danger_planes={env_k!r} but model.danger_planes={k}: the training env must emit the planes the "
            "model reads (leave env.danger_planes at its default, ${model.danger_planes})"
        )


#: the value of ``init`` in a preset that needs one (``variant=fast_finetune``): the command line must give it
#: (Hydra's ``???`` cannot mark it: merging ``???`` over the root's ``null`` keeps the ``null``)
INIT_REQUIRED = "required"
#: model options an ``init`` checkpoint may hold other values of: the trunk's arithmetic (the weights are float32
#: either way); every other option (the layers, the input planes, the filter, the masks) must be the run's
INIT_FREE_MODEL_OPTIONS = ("compute_dtype",)


def _check_init_key(cfg: Mapping[str, Any]) -> None:
    """``init``: null, or a non-empty path (:data:`INIT_REQUIRED`, a preset's required value left unset: one line
    naming it)."""
    init = cfg.get("init")
    if init == INIT_REQUIRED:
        raise ValueError(
            "init=<checkpoint> is required here: the run dir or .pt whose network this run fine-tunes (e.g. "
            "init=models/a3c_distilled_static.pt)"
        )
    if init is not None and (not isinstance(init, str) or not init.strip()):
        raise ValueError(f"init must be null or a checkpoint path (a run dir or .pt), got {init!r}")


def check_init(init: str | Path, cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The checkpoint of ``init=`` (a train or distill run directory: its ``final.pt``, else ``last.pt``; a shipped
    ``models/<name>.pt``; any checkpoint file: :func:`pomrl.checkpoint.find_checkpoint`), checked against the run
    config ``cfg``: its model options must be the run's (but :data:`INIT_FREE_MODEL_OPTIONS`) and its weights
    must load into the run's network. Returns the checkpoint (its ``path`` added); ValueError (one line) when it
    is missing, unreadable or another network."""
    from ..checkpoint import KINDS, find_checkpoint, load_checkpoint
    from ..models import make_actor_critic

    try:
        path = find_checkpoint(init)
        data = load_checkpoint(path, kinds=tuple(KINDS))
        theirs = model_options(data["config"].get("model", {}))
    except ValueError as e:
        raise ValueError(f"init: {e}") from None
    ours = model_options(cfg["model"])
    diffs = [k for k in sorted(ours) if k not in INIT_FREE_MODEL_OPTIONS and theirs[k] != ours[k]]
    if diffs:
        key = diffs[0]
        more = f" (and {len(diffs) - 1} more)" if len(diffs) > 1 else ""
        raise ValueError(
            f"init={init}: the checkpoint's network has model.{key}={theirs[key]!r}, this run's "
            f"model.{key}={ours[key]!r}{more}: set model.{key}={theirs[key]!r}"
        )
    try:
        make_actor_critic(cfg["model"]).load_state_dict(data["model"])
    except RuntimeError as e:
        raise ValueError(f"init={init}: its weights do not fit the run's network: {str(e).splitlines()[0]}") from None
    data["path"] = str(path)
    return data


def _check_research_options(cfg: Mapping[str, Any], k: int) -> None:
    """The research options of issues 11-12 (docs/mcts.md): ``demo.trigger``, ``demo.acting``, ``demo.planner``,
    ``demo.tie_break``, ``demo.rollout_policy``,
    ``demo.budget`` (+ ``adaptive_ratio``), ``demo.action_filter``, ``demo.opponent_model`` (+ ``opp_model_lr``,
    ``opp_model_steps``), and ``model.action_filter: safe``, whose demonstrators must filter too (missing keys take
    the paper's values)."""
    from ..mcts.demonstrator import ACTINGS, BUDGETS, PLANNERS, ROLLOUT_POLICIES, TRIGGERS
    from ..mcts.uct import ACTION_FILTERS, OPPONENT_MODELS, TIE_BREAKS

    demo = cfg["demo"]
    for key, choices, default in (
        ("trigger", TRIGGERS, "always"),
        ("acting", ACTINGS, "planner"),
        ("planner", PLANNERS, "uct"),
        ("budget", BUDGETS, "fixed"),
        ("action_filter", ACTION_FILTERS, "none"),
        ("opponent_model", tuple(OPPONENT_MODELS), "random"),
        ("tie_break", TIE_BREAKS, "first"),
        ("rollout_policy", ROLLOUT_POLICIES, "random"),
    ):
        if demo.get(key, default) not in choices:
            raise ValueError(f"demo.{key} must be one of {' | '.join(choices)}, got {demo.get(key)!r}")
    if "adaptive_ratio" in demo:
        _num(demo, "adaptive_ratio", 1.0, "demo.")
    if "opp_model_lr" in demo:
        _num(demo, "opp_model_lr", 0.0, "demo.", strict=True)
    if "opp_model_steps" in demo:
        _int(demo, "opp_model_steps", 0, "demo.")
    model_filter = cfg["model"].get("action_filter", "none")
    if model_filter == "safe" and k > 0 and demo.get("action_filter", "none") != "safe":
        raise ValueError(
            "model.action_filter=safe needs demo.action_filter=safe when k > 0: a demonstrator's move must be an "
            "action the filtered policy can take"
        )


def config_differences(
    saved: Mapping[str, Any], current: Mapping[str, Any], prefix: str = "", ignore=RESUME_MUTABLE
) -> list[str]:
    """The dotted keys where two configs differ, ignoring the ``ignore`` keys (the :data:`RESUME_MUTABLE` ones
    unless told otherwise)."""
    out = []
    for key in sorted(set(saved) | set(current)):
        if prefix + key in ignore:
            continue
        a, b = saved.get(key, "<missing>"), current.get(key, "<missing>")
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            out += config_differences(a, b, f"{prefix}{key}.", ignore)
        elif a != b:
            out.append(f"{prefix}{key}")
    return out


def upgrade_saved_config(saved: Mapping[str, Any]) -> dict[str, Any]:
    """A run's saved config under today's key names (``algo.rollout`` is now ``algo.collect``) and with the keys
    added since at the values that meant what the run did (``init: null``; ``env.danger_planes``: the model's,
    0 before training read danger planes; ``algo.reuse_acting_graph: false``; and the other :data:`KEYS_ADDED`:
    ``algo.critic_warmup_frames: 0``, ``algo.safety_start_frames: 0``, ``algo.student_coeff: 0``, ``demo.planner:
    uct``, ``model.student_head: false``, ...), so a run saved before a rename or an addition resumes."""
    saved = dict(saved)
    saved.setdefault("init", None)
    env = saved.get("env")
    if isinstance(env, Mapping) and "danger_planes" not in env:
        model = saved.get("model")
        k = model.get("danger_planes", 0) if isinstance(model, Mapping) else 0
        saved["env"] = {**env, "danger_planes": k}
    algo = saved.get("algo")
    if isinstance(algo, Mapping) and "rollout" in algo and "collect" not in algo:
        algo = dict(algo)
        algo["collect"] = algo.pop("rollout")
        saved["algo"] = algo
    for group, added in KEYS_ADDED.items():
        node = saved.get(group)
        if isinstance(node, Mapping) and any(key not in node for key in added):
            saved[group] = {**added, **node}
    return saved


def override_key(override: str) -> str:
    """The config key a command-line override names: ``algo.lr`` of ``algo.lr=0.01``, ``logger`` of
    ``logger=tensorboard`` (a leading ``+``, ``++`` or ``~`` dropped)."""
    return override.split("=", 1)[0].lstrip("+~")


def _mutable_prefix(key: str) -> str | None:
    """The shortest prefix of a dotted key that is a :data:`RESUME_MUTABLE` key (None if there is none)."""
    parts = key.split(".")
    for i in range(1, len(parts) + 1):
        if ".".join(parts[:i]) in RESUME_MUTABLE:
            return ".".join(parts[:i])
    return None


def _is_hydra_key(key: str) -> bool:
    return key == "hydra" or key.startswith(("hydra.", "hydra/"))


def is_bare_resume(overrides: list[str] | tuple[str, ...]) -> bool:
    """Whether a ``resume=<run dir>`` command names nothing but ``resume``, the :data:`RESUME_MUTABLE` keys
    (budgets, reporting) and ``hydra.*``: such a run goes on with its own saved config (:func:`resumed_config`)
    instead of checking a repeated one."""
    return all(_is_hydra_key(key) or _mutable_prefix(key) for key in map(override_key, overrides))


def resumed_config(
    saved: Mapping[str, Any], current: Mapping[str, Any], overrides: list[str] | tuple[str, ...]
) -> dict[str, Any]:
    """The config of a bare resume (:func:`is_bare_resume`): the run's saved config (under today's names,
    :func:`upgrade_saved_config`), with each :data:`RESUME_MUTABLE` key that the command names (a whole group such
    as ``logger`` when an override touches it) taken from the command's composed config ``current``."""
    import copy

    out = copy.deepcopy(upgrade_saved_config(saved))
    for key in map(override_key, overrides):
        prefix = None if _is_hydra_key(key) else _mutable_prefix(key)
        if prefix is None:
            continue
        *parents, leaf = prefix.split(".")
        src, dst = current, out
        for part in parents:
            src, dst = src[part], dst.setdefault(part, {})
        if leaf in src:
            dst[leaf] = copy.deepcopy(src[leaf])
        else:  # ``~key``: the command removed it
            dst.pop(leaf, None)
    return out


def load_resume_checkpoint(run_dir: str | Path) -> dict[str, Any]:
    """``<run_dir>/last.pt`` with its config under today's names; ValueError (one line) if the directory or its
    checkpoint is missing or unreadable."""
    from ..checkpoint import LAST, load_checkpoint

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ValueError(f"resume={run_dir}: no such run directory")
    if not (run_dir / LAST).is_file():
        raise ValueError(f"resume={run_dir}: no checkpoint {run_dir / LAST}")
    ckpt = load_checkpoint(run_dir / LAST)
    ckpt["config"] = upgrade_saved_config(ckpt["config"])
    return ckpt


def check_resume(run_dir: str | Path, current: Mapping[str, Any]) -> dict[str, Any]:
    """Load ``<run_dir>/last.pt`` and check the config; returns the checkpoint. ValueError (one line) if the
    directory or its checkpoint is missing or unreadable, or its config differs (other than budgets and
    reporting)."""
    ckpt = load_resume_checkpoint(run_dir)
    diffs = config_differences(ckpt["config"], current)
    if diffs:
        key = diffs[0]
        a, b = _get(ckpt["config"], key), _get(current, key)
        more = f" (and {len(diffs) - 1} more)" if len(diffs) > 1 else ""
        raise ValueError(f"resume={run_dir}: config differs from the run's at {key}: run {a!r}, now {b!r}{more}")
    return ckpt


def _get(cfg: Mapping, dotted: str):
    node: Any = cfg
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return "<missing>"
        node = node[part]
    return node
