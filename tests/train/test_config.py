"""Config validation: bad configurations are refused before anything starts, with one line, writing nothing."""

from __future__ import annotations

import copy
import re

import pytest
from train_helpers import compose_cfg, train_cli

from pomrl.a3c.config import config_differences, is_bare_resume, resumed_config, validate_train_config
from pomrl.train import check_group_choices


def test_default_config_is_valid_and_aliases_reach_the_groups():
    cfg = compose_cfg("opp=simple", "k=3", "rollouts=150")
    validate_train_config(cfg)
    assert cfg["workers"] == 4  # default max(2, k + 1): `make train k=3` works on 2 cores
    assert compose_cfg()["workers"] == 2
    assert cfg["opp"]["name"] == "simple"
    assert cfg["demo"]["rollouts"] == 150
    assert cfg["k"] == 3
    validate_train_config(compose_cfg("k=0", "algo=a3c"))


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["k=3", "workers=2"], "k must be <= workers"),
        (["rollouts=0"], "rollouts must be >= 1"),
        (["demo.depth=0"], "demo.depth must be >= 1"),
        (["opp.name=nobody"], "unknown opponent 'nobody'"),
        (["total_frames=-5"], "total_frames must be >= 0"),
        (["total_frames=0", "time_limit_s=0"], "no budget"),
        (["time_limit_s=-1"], "time_limit_s must be >= 0"),
        (["algo=a3c", "k=1"], "algo=a3c has no demonstrators"),
        (["demo=none", "k=1"], "need a demonstrator"),
        (["algo.t_max=0"], "algo.t_max must be >= 1"),
        (["algo.lr=0"], "algo.lr must be > 0"),
        (["env.num_envs=0"], "env.num_envs must be >= 1"),
        (["model.activation=gelu"], "unknown model.activation"),
        (["eval_games=-1"], "eval_games must be >= 0"),
        (["eval_every_s=-5"], "eval_every_s must be >= 0"),
        (["eval_seed=-1"], "eval_seed must be >= 0"),
        (["eval_modes=[greedy,argmax]"], "eval_modes: unknown policy mode 'argmax'"),
        (["eval_modes=[]"], "eval_modes must be a non-empty list"),
        (["eval_modes=[sample,sample]"], "eval_modes must be a non-empty list of distinct"),
        (["algo.reuse_acting_graph=yes"], "algo.reuse_acting_graph must be true | false, got 'yes'"),
        (["algo.reuse_acting_graph=1"], "algo.reuse_acting_graph must be true | false, got 1"),
        (["algo.critic_warmup_frames=-1"], "algo.critic_warmup_frames must be >= 0, got -1"),
        (["algo.critic_warmup_frames=0.5"], "algo.critic_warmup_frames must be an integer, got 0.5"),
        (["algo.safety_start_frames=-1"], "algo.safety_start_frames must be >= 0, got -1"),
        (["algo.student_coeff=1.0"], "algo.student_coeff > 0 trains the student head: it needs model.student_head=tr"),
        (
            ["algo.safety_start_frames=1000"],
            "algo.safety_start_frames > 0 delays the safety term: it needs algo.safety_c",
        ),
        (["eval_select=best", "eval_every_s=60"], "eval_select must be none | greedy | sample, got 'best'"),
        (["eval_select=greedy"], "eval_select=greedy chooses among the periodic evaluations: needs eval_every_s > 0"),
        (["eval_select=greedy", "eval_every_s=60", "eval_games=0"], "needs eval_every_s > 0 and eval_games > 0"),
        (["eval_select=greedy", "eval_every_s=60", "eval_modes=[sample]"], "eval_select=greedy is not one of eval_"),
        (["eval_select=sample", "eval_every_s=60", "eval_select_seed=0"], "eval_select_seed=0 is eval_seed"),
        (["eval_select=sample", "eval_every_s=60", "eval_select_seed=-1"], "eval_select_seed must be >= 0"),
    ],
)
def test_bad_values_raise_one_line_value_errors(overrides, message):
    with pytest.raises(ValueError, match=message) as e:
        validate_train_config(compose_cfg(*overrides))
    assert "\n" not in str(e.value)


def test_unknown_group_choice_is_caught_before_hydra():
    with pytest.raises(ValueError, match="unknown opponent 'nobody'"):
        check_group_choices(["opp=nobody"])
    with pytest.raises(ValueError, match="unknown algo 'ppo'"):
        check_group_choices(["k=0", "algo=ppo"])
    check_group_choices(["opp=static,simple", "k=3", "hydra.run.dir=x"])


def test_resume_differences_ignore_budgets_only():
    a = compose_cfg()
    b = copy.deepcopy(a)
    b["total_frames"] = a["total_frames"] * 2
    b["time_limit_s"] = 60
    b.update(eval_games=8, eval_every_s=30, eval_seed=5, eval_modes=["sample"])  # reporting: may change too
    b["allow_oversubscribe"] = True
    assert config_differences(a, b) == []
    b["algo"]["lr"] = 1e-3
    b["k"] = 0
    assert config_differences(a, b) == ["algo.lr", "k"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["k=3", "workers=2"], "k must be <= workers"),
        (["rollouts=0"], "rollouts must be >= 1"),
        (["opp=nobody"], "unknown opponent 'nobody'"),
        (["resume=runs/nothing_here"], "no such run directory"),
    ],
)
def test_cli_bad_config_exits_2_with_one_line_and_writes_nothing(tmp_path, args, message):
    p = train_cli(args, tmp_path, timeout=60)
    assert p.returncode == 2, p.stderr
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith("pomrl.train: error:") and message in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_tensorboard_logger_needs_its_package():
    cfg = compose_cfg("logger=tensorboard")
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        with pytest.raises(ValueError, match="needs the tensorboard package"):
            validate_train_config(cfg)
    else:
        validate_train_config(cfg)


def test_demo_share_weight_keeps_the_target_share():
    from pomrl.a3c.shared import demo_share_weight

    assert demo_share_weight(0.0, 0.3) == 1.0  # off
    assert demo_share_weight(1 / 24, 0.0) == 1.0  # before any update
    assert demo_share_weight(0.5, 0.1) == 1.0  # already below the target: never up-weighted
    for f in (0.1, 0.31, 0.5):
        w = demo_share_weight(1 / 24, f)
        assert w < 1 and abs(w * f / (w * f + 1 - f) - 1 / 24) < 1e-12


def test_demo_share_is_validated():
    import pytest
    from train_helpers import compose_cfg

    from pomrl.a3c.config import validate_train_config

    cfg = compose_cfg("algo.demo_share=1.5")
    with pytest.raises(ValueError, match=r"algo.demo_share must be a number in \[0, 1\)"):
        validate_train_config(cfg)


def test_auto_resume_continues_an_unfinished_run_and_skips_a_spent_one(tmp_path):
    from pomrl.checkpoint import save_checkpoint
    from pomrl.train import auto_resume

    cfg = {"resume": "auto", "total_frames": 0, "time_limit_s": 100}
    assert auto_resume(dict(cfg), tmp_path) is None  # no checkpoint: a fresh run
    payload = {"model": {}, "optimizer": {}, "config": {}, "counters": {"frames": 10, "wall_s": 50.0}}
    save_checkpoint(tmp_path / "last.pt", payload)
    c = dict(cfg)
    assert auto_resume(c, tmp_path) is None and c["resume"] == str(tmp_path)
    save_checkpoint(tmp_path / "last.pt", {**payload, "counters": {"frames": 10, "wall_s": 101.0}})
    c = dict(cfg)
    assert "budget is spent" in auto_resume(c, tmp_path) and c["resume"] is None


def test_renamed_keys_and_a_users_config_dir(tmp_path):
    from pomrl.config import ConfigError
    from pomrl.config import check_group_choices as check

    with pytest.raises(ConfigError, match=r"^algo.rollout= is now algo.collect="):
        check(["algo.rollout=collector"], "config")
    with pytest.raises(ConfigError, match=r"^opponent_model= is now demo.opponent_model="):
        check(["+opponent_model=static"], "evaluate")
    with pytest.raises(ValueError, match="algo.rollout is now algo.collect"):
        cfg = compose_cfg()
        cfg["algo"]["rollout"] = "loop"
        validate_train_config(cfg)
    (tmp_path / "opp").mkdir()
    (tmp_path / "opp" / "statue.yaml").write_text("name: static\n")
    with pytest.raises(ConfigError, match="unknown opponent 'statue'"):
        check(["opp=statue"], "evaluate")
    check(["--config-dir", str(tmp_path), "opp=statue"], "evaluate")
    check([f"--config-dir={tmp_path}", "opp=static,statue"], "config")


def test_a_run_saved_with_algo_rollout_resumes_as_algo_collect():
    from pomrl.a3c.config import upgrade_saved_config

    cfg = compose_cfg()
    old = copy.deepcopy(cfg)
    old["algo"]["rollout"] = old["algo"].pop("collect")
    assert config_differences(upgrade_saved_config(old), cfg) == []


def test_a_run_saved_with_the_plain_loop_resumes_under_the_collector_default():
    """``algo.collect`` changes how the same actions and gradients are collected (tests/train/
    test_reuse_acting_graph.py), not what is learned: it is resume-mutable, so a run saved under the old default
    (``loop``) resumes under today's (``collector``)."""
    cfg = compose_cfg()
    assert cfg["algo"]["collect"] == "collector"
    old = copy.deepcopy(cfg)
    old["algo"]["collect"] = "loop"
    assert config_differences(old, cfg) == []
    old["algo"]["lr"] = 1.0
    assert config_differences(old, cfg) == ["algo.lr"]


def test_a_run_saved_before_init_env_danger_planes_and_demo_planner_resumes():
    from pomrl.a3c.config import upgrade_saved_config

    cfg = compose_cfg()
    old = copy.deepcopy(cfg)
    del old["init"], old["env"]["danger_planes"], old["demo"]["planner"]
    assert config_differences(old, cfg) == ["demo.planner", "env.danger_planes", "init"]
    assert config_differences(upgrade_saved_config(old), cfg) == []
    assert "danger_planes" not in old["env"]  # the saved config itself is left as it was


def test_a_run_saved_before_demo_tie_break_resumes_with_the_first_action():
    from pomrl.a3c.config import upgrade_saved_config

    cfg = compose_cfg()
    old = copy.deepcopy(cfg)
    del old["demo"]["tie_break"]
    assert config_differences(old, cfg) == ["demo.tie_break"]
    assert upgrade_saved_config(old)["demo"]["tie_break"] == "first"
    assert config_differences(upgrade_saved_config(old), cfg) == []
    with pytest.raises(ValueError, match=re.escape("demo.tie_break must be one of first | random, got 'last'")):
        validate_train_config(compose_cfg("demo.tie_break=last"))


def test_impossible_worker_counts_are_refused_unless_oversubscription_is_allowed():
    from pomrl.a3c.config import WORKER_RSS_GB, check_worker_memory, total_memory_bytes

    total = total_memory_bytes()
    assert total is not None and total > 2**30  # /proc/meminfo (or sysconf) is readable here
    cfg = compose_cfg("k=99")
    assert cfg["workers"] == 100 and cfg["allow_oversubscribe"] is False
    with pytest.raises(ValueError, match=r"^100 workers need ~50 GB resident \(~0.5 GB each\), more than") as e:
        check_worker_memory(cfg, total_bytes=23 * 2**30)
    assert "machine's 23.0 GB; set allow_oversubscribe=true to start anyway" in str(e.value)
    check_worker_memory(compose_cfg("k=3"), total_bytes=23 * 2**30)  # 4 workers fit
    check_worker_memory({**cfg, "allow_oversubscribe": True}, total_bytes=23 * 2**30)  # bypassed
    # the validation refuses it on this machine too (when 100 workers do not fit) and only the check is bypassed
    if 100 * WORKER_RSS_GB * 2**30 > total:
        with pytest.raises(ValueError, match="100 workers need"):
            validate_train_config(cfg)
    validate_train_config({**cfg, "allow_oversubscribe": True})
    with pytest.raises(ValueError, match="k must be <= workers"):
        validate_train_config({**cfg, "workers": 50, "allow_oversubscribe": True})
    with pytest.raises(ValueError, match="allow_oversubscribe must be true"):
        validate_train_config({**cfg, "allow_oversubscribe": "yes"})


def test_cli_refuses_impossible_worker_counts_before_anything_starts(tmp_path):
    from pomrl.a3c.config import WORKER_RSS_GB, total_memory_bytes

    workers = int(total_memory_bytes() / 2**30 / WORKER_RSS_GB) + 10  # 56 on a 23 GB machine
    p = train_cli([f"k={workers - 1}"], tmp_path, timeout=300)
    assert p.returncode == 2, p.stderr
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith(f"pomrl.train: error: {workers} workers need ~")
    assert lines[0].endswith("set allow_oversubscribe=true to start anyway")
    assert list(tmp_path.iterdir()) == []  # no run dir, no file


def test_forkserver_start_preloads_the_worker_imports_and_spawn_is_unchanged():
    from multiprocessing import forkserver

    from pomrl.a3c.runner import FORKSERVER_PRELOAD, mp_context

    assert mp_context("spawn").get_start_method() == "spawn"
    ctx = mp_context("forkserver")
    assert ctx.get_start_method() == "forkserver"
    assert forkserver._forkserver._preload_modules == list(FORKSERVER_PRELOAD)  # set before the server starts
    for name in FORKSERVER_PRELOAD:  # every preloaded module imports (the server skips a failing one silently)
        __import__(name)


def test_a_bare_resume_names_only_budgets_reporting_and_hydra_keys():
    assert is_bare_resume(["resume=runs/x"])
    assert is_bare_resume(["resume=runs/x", "time_limit_s=3600", "logger=tensorboard", "hydra.run.dir=d"])
    assert is_bare_resume(["resume=runs/x", "+eval_games=50", "algo.reuse_acting_graph=false"])
    assert not is_bare_resume(["resume=runs/x", "opp=simple"])  # a repeated override: the strict check
    assert not is_bare_resume(["variant=fast_a3c", "resume=runs/x"])
    assert not is_bare_resume(["resume=runs/x", "algo.lr=0.01"])


def test_a_bare_resume_keeps_the_saved_config_but_the_budgets_and_reporting_it_names():
    saved = compose_cfg("variant=fast_a3c", "opp=simple", "seed=3", "time_limit_s=600")
    overrides = ["resume=runs/x", "time_limit_s=1800", "eval_games=50", "algo.reuse_acting_graph=false"]
    current = compose_cfg(*overrides)  # the defaults, but for the keys named
    assert config_differences(saved, current)  # the strict check would refuse it
    out = resumed_config(copy.deepcopy(saved), current, overrides)
    assert config_differences(saved, out) == []  # nothing but resume-mutable keys differ
    assert out["time_limit_s"] == 1800 and out["resume"] == "runs/x" and out["eval_games"] == 50
    assert out["algo"] == {**saved["algo"], "reuse_acting_graph": False}  # a nested key, alone
    assert out["opp"]["name"] == "simple" and out["seed"] == 3 and out["env"] == saved["env"]
    assert out["stats_window"] == saved["stats_window"] and out["logger"] == saved["logger"]  # not named
    validate_train_config(out)


def test_a_run_saved_before_model_critic_resumes_with_the_papers_shared_trunk():
    from pomrl.a3c.config import upgrade_saved_config

    cfg = compose_cfg()
    old = copy.deepcopy(cfg)
    assert old["model"].pop("critic") == "shared"
    assert upgrade_saved_config(old)["model"]["critic"] == "shared"
    assert config_differences(upgrade_saved_config(old), cfg) == []
