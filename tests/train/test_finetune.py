"""Fine-tuning a distilled student with A3C (``variant=fast_finetune``): the training env's danger planes
(``env.danger_planes``, the same planes as evaluation's and distillation's), ``init=`` (a checkpoint's network
weights at step 0, its model options checked), the demonstrator path on danger planes, and a tiny run from the
shipped student ``models/a3c_distilled_static.pt``."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest
import torch
from train_helpers import compose_cfg, train_cli

from pomrl.a3c.config import check_init, validate_train_config
from pomrl.a3c.factories import make_demonstrator, make_worker_env
from pomrl.a3c.worker import collect_window, step_keys
from pomrl.checkpoint import load_checkpoint, policy_from_weights
from pomrl.models import make_actor_critic
from pomrl.objectives import a3c_loss, make_a3c_losses

ROOT = Path(__file__).resolve().parents[2]
STUDENT = ROOT / "models" / "a3c_distilled_static.pt"
#: a tiny fine-tuning run: one worker, 4 games, 5-step windows, 2 evaluation games per mode
TINY_FT = [
    "variant=fast_finetune",
    f"init={STUDENT}",
    "workers=1",
    "env.num_envs=4",
    "algo.t_max=5",
    "log_every_s=1",
    "checkpoint_every_s=2",
    "progress=false",
    "eval_games=2",
    "time_limit_s=0",
]


def _trunk_inputs(policy) -> list[torch.Tensor]:
    """Record every observation the CheckpointPolicy's network reads (a forward pre-hook on the trunk)."""
    seen: list[torch.Tensor] = []
    policy.model.module[0].module.register_forward_pre_hook(lambda m, args: seen.append(args[0].detach().clone()))
    return seen


def test_the_training_env_emits_the_planes_that_evaluation_computes_for_the_same_states():
    """CheckpointPolicy (pomrl.evaluate, the run's evaluation) fed the env's states and seats step by step reads
    exactly the env's observations, danger planes included, over games that end and restart."""
    k = 10
    cfg = compose_cfg("model.danger_planes=10", "opp=random", "model.compute_dtype=float32")
    env = make_worker_env(cfg, 6, 3)
    assert env.observation_spec["observation"].shape == (6, 28 + k, 8, 8)
    policy = policy_from_weights(make_actor_critic(cfg["model"]).state_dict(), cfg["model"])
    assert policy.danger_planes == k
    seen = _trunk_inputs(policy)
    gen = torch.Generator().manual_seed(0)
    td = env.reset()
    for _ in range(120):
        policy.probs(td["state"].numpy(), td["seat"].numpy())
        torch.testing.assert_close(seen[-1], td["observation"], rtol=0, atol=0)
        td.set("action", torch.randint(0, 6, (6,), generator=gen))
        _, td = env.step_and_maybe_reset(td)
    assert len(seen) == 120
    assert torch.stack(seen)[:, :, 28:].any()  # the danger planes were not all empty


def test_the_training_env_emits_the_planes_that_distillation_trains_on():
    """pomrl.distill's DaggerGames on the same games (same seed) holds the same observations as the env."""
    from pomrl.distill import DaggerGames
    from pomrl.envs import MiniPommermanEnv
    from pomrl.envs.games import step_games

    cfg = {"seed": 4, "num_envs": 5, "env": {"start_mode": "random_corners", "tie_mode": "paper"}}
    games = DaggerGames(cfg, "simple", 10, capacity=1)
    seed = int(np.random.SeedSequence(4, spawn_key=(7,)).generate_state(1, np.uint64)[0] >> 1)
    env = MiniPommermanEnv(num_envs=5, opponent="simple", seed=seed, safe_mask=True, danger_planes=10)
    td = env.reset()
    rng = np.random.default_rng(0)
    for _ in range(30):
        assert np.array_equal(games.observation(), td["observation"].numpy())
        actions = rng.integers(0, 6, 5)
        games.out = step_games(games.g, actions)
        td.set("action", torch.from_numpy(actions))
        td = env.step(td)["next"]
        if td["done"].any():
            break


def test_model_danger_planes_are_trained_on_an_env_that_emits_them():
    cfg = compose_cfg("model.danger_planes=4")
    validate_train_config(cfg)  # no longer refused
    assert cfg["env"]["danger_planes"] == 4  # derived from the model's
    env = make_worker_env(cfg, 2, 0)
    model = make_actor_critic(cfg["model"], observation_spec=env.observation_spec, action_spec=env.action_spec)
    assert model.get_policy_operator()(env.reset())["logits"].shape == (2, 6)
    cfg["env"].pop("danger_planes")  # a user's env config without the key: the model's planes
    assert make_worker_env(cfg, 2, 0).observation_spec["observation"].shape[1] == 32
    default = compose_cfg()
    assert default["env"]["danger_planes"] == 0 and "init" in default and default["init"] is None
    assert make_worker_env(default, 2, 0).observation_spec["observation"].shape[1] == 28


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["model.danger_planes=4", "env.danger_planes=3"], "env.danger_planes=3 but model.danger_planes=4"),
        (["variant=fast_finetune"], "init=<checkpoint> is required here"),
        (["init=''"], "init must be null or a checkpoint path"),
    ],
)
def test_bad_danger_planes_and_init_values_raise_one_line(overrides, message):
    with pytest.raises(ValueError, match=re.escape(message)) as e:
        validate_train_config(compose_cfg(*overrides))
    assert "\n" not in str(e.value)


def test_the_preset_is_the_recipe_without_the_filter_on_danger_planes():
    cfg = compose_cfg("variant=fast_finetune", f"init={STUDENT}")
    validate_train_config(cfg)
    assert cfg["model"]["action_filter"] == "none" and cfg["demo"]["action_filter"] == "none"
    assert cfg["model"]["danger_planes"] == 10 and cfg["env"]["danger_planes"] == 10
    assert cfg["k"] == 0 and cfg["algo"]["lr"] == 1e-4 and cfg["opp"]["name"] == "static"
    recipe = compose_cfg("variant=fast_static")
    for key in ("gamma", "entropy_coeff", "demo_share", "t_max"):
        assert cfg["algo"][key] == recipe["algo"][key]
    assert cfg["env"]["start_mode"] == recipe["env"]["start_mode"] and cfg["eval_modes"] == recipe["eval_modes"]
    data = check_init(cfg["init"], cfg)  # the shipped student fits the preset
    assert data["path"] == str(STUDENT)


def test_init_refuses_a_missing_checkpoint_and_another_network(tmp_path):
    cfg = compose_cfg("variant=fast_finetune", f"init={tmp_path / 'nowhere.pt'}")
    with pytest.raises(ValueError, match=r"^init: checkpoint .*nowhere\.pt: no such file or run directory$"):
        check_init(cfg["init"], cfg)
    with pytest.raises(ValueError, match=r"a directory with neither final\.pt nor last\.pt"):
        check_init(tmp_path, cfg)
    cfg = compose_cfg("variant=fast_finetune", "model.danger_planes=3", f"init={STUDENT}")
    with pytest.raises(ValueError, match=r"model\.danger_planes=10, this run's model\.danger_planes=3") as e:
        check_init(cfg["init"], cfg)
    assert "\n" not in str(e.value)
    cfg = compose_cfg("variant=fast_static", f"init={STUDENT}")  # the filtered recipe on 28 planes
    with pytest.raises(ValueError, match=r"model\.action_filter='none', this run's model\.action_filter='safe'"):
        check_init(cfg["init"], cfg)
    ok = compose_cfg("variant=fast_finetune", f"init={STUDENT}", "model.compute_dtype=float32")
    check_init(ok["init"], ok)  # the trunk's arithmetic may differ


def test_init_loads_every_weight_at_step_0_with_a_fresh_optimiser():
    from pomrl.a3c.runner import _make_model

    cfg = compose_cfg("variant=fast_finetune", f"init={STUDENT}")
    data = check_init(cfg["init"], cfg)
    model, optimizer, start = _make_model(cfg, None, data)
    saved = load_checkpoint(STUDENT, kinds=("model",))["model"]
    state = model.state_dict()
    assert state.keys() == saved.keys()
    for key, value in saved.items():  # policy and value heads, the trunk: all of it
        assert torch.equal(state[key], value), key
    assert start["frames"] == 0 and start["updates"] == 0
    for group in optimizer.param_groups:
        assert group["lr"] == 1e-4
        for p in group["params"]:
            assert not optimizer.state[p]["exp_avg"].any() and float(optimizer.state[p]["step"]) == 0
    fresh, _, _ = _make_model(cfg, None)  # without init: fresh weights
    assert not torch.equal(fresh.state_dict()[next(iter(saved))], saved[next(iter(saved))])


def test_a_demonstrator_window_on_danger_planes_feeds_the_imitation_loss():
    """PI-A3C (k > 0) with danger planes: the planner acts on the env (its search reads states, not planes), the
    window's observations carry 28 + K planes, the imitation loss reads them; demo.rollout_policy=network (the
    rollouts featurize leaf states themselves) and the demonstration replay take the danger planes too."""
    from pomrl.a3c.demo_replay import make_demo_replay

    cfg = compose_cfg(
        "variant=fast_finetune", f"init={STUDENT}", "k=1", "rollouts=4", "demo.rollout_policy=network",
        "algo.demo_replay=64", "model.compute_dtype=float32",
    )  # fmt: skip
    validate_train_config(cfg)
    env = make_worker_env(cfg, 3, 1)
    model = make_actor_critic(cfg["model"], observation_spec=env.observation_spec, action_spec=env.action_spec)
    model.load_state_dict(load_checkpoint(STUDENT, kinds=("model",))["model"])
    demo = make_demonstrator(cfg, 2, model)
    losses = make_a3c_losses(model, cfg["algo"])
    root, nxt = step_keys(False, True)
    with torch.no_grad():
        window, _ = collect_window(env, demo, env.reset(), 4, root + [("next", k) for k in nxt])
    assert window["observation"].shape == (3, 4, 38, 8, 8)
    assert torch.equal(window["expert_action"], window["action"])
    loss, logs = a3c_loss(losses, window, is_demo=True)
    loss.backward()
    assert np.isfinite(logs["imitation"]) and logs["imitation"] > 0
    first_conv = next(p for n, p in model.named_parameters() if n.endswith("layers.1.0.weight"))
    assert first_conv.shape[1] == 38 and first_conv.grad.abs().sum() > 0
    replay = make_demo_replay(cfg)
    assert replay.write(window) == 12
    back = replay.sample()
    flat = window.reshape(-1)["observation"]
    for i in range(back.numel()):  # bit for bit: every sampled observation is one of the window's
        assert (flat == back["observation"][i]).flatten(1).all(1).any()
    env.close()


def test_a_short_finetuning_run_starts_from_the_student_and_writes_its_records(tmp_path):
    from pomrl.a3c.metrics import read_metrics
    from pomrl.a3c.runner import run_training

    cfg = compose_cfg(*TINY_FT, "total_frames=2000")
    validate_train_config(cfg)
    res = run_training(cfg, tmp_path, stream=open(os.devnull, "w"))
    assert res.status == "finished", res.error
    assert res.frames >= 2000 and res.updates == res.frames // 20
    m = read_metrics(tmp_path / "metrics.csv")
    assert m["train/frames"][-1] == res.frames and np.isfinite(m["loss/explained_variance"]).any()
    final = load_checkpoint(tmp_path / "final.pt")
    assert final["config"]["init"] == str(STUDENT) and final["config"]["env"]["danger_planes"] == 10
    saved = load_checkpoint(STUDENT, kinds=("model",))["model"]
    # Adam moves each weight by at most ~lr per update (|m_hat| / sqrt(v_hat) <= ~3.2 with the default betas)
    drift = max(float((final["model"][k] - v).abs().max()) for k, v in saved.items())
    assert 0 < drift <= 4 * 1e-4 * res.updates
    assert (tmp_path / "eval.json").is_file()


def test_a_critic_warmup_run_keeps_the_students_policy_and_trains_its_value_head(tmp_path):
    """algo.critic_warmup_frames longer than the run: the run's final weights hold the student's trunk and policy
    head bit for bit, and a value head that learnt; a run saved before the key existed resumes with it at 0."""
    from pomrl.a3c.config import config_differences, upgrade_saved_config
    from pomrl.a3c.metrics import read_metrics
    from pomrl.a3c.runner import run_training

    cfg = compose_cfg(*TINY_FT, "total_frames=1000", "algo.critic_warmup_frames=100000")
    validate_train_config(cfg)
    res = run_training(cfg, tmp_path, stream=open(os.devnull, "w"))
    assert res.status == "finished", res.error
    final = load_checkpoint(tmp_path / "final.pt")["model"]
    saved = load_checkpoint(STUDENT, kinds=("model",))["model"]
    value_keys = [k for k in final if k.startswith("module.2.")]  # ActorValueOperator: (trunk, policy, value)
    assert len(value_keys) == 2
    for k, v in saved.items():
        if k in value_keys:
            assert (final[k] - v).abs().max() > 0, k
        else:
            torch.testing.assert_close(final[k], v, rtol=0, atol=0)
    m = read_metrics(tmp_path / "metrics.csv")
    assert np.isfinite(m["loss/critic"]).any() and np.isfinite(m["loss/explained_variance"]).any()
    old = {**cfg, "algo": {k: v for k, v in cfg["algo"].items() if k != "critic_warmup_frames"}}
    assert upgrade_saved_config(old)["algo"]["critic_warmup_frames"] == 0
    assert config_differences(upgrade_saved_config(old), compose_cfg(*TINY_FT, "total_frames=1000")) == []


@pytest.mark.slow
def test_the_finetune_command_line_writes_init_into_config_yaml(tmp_path):
    run = tmp_path / "run"
    p = train_cli([*TINY_FT, "total_frames=1000", f"hydra.run.dir={run}"], tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr
    assert f"init: the network's weights from {STUDENT}" in p.stderr
    text = (run / "config.yaml").read_text()
    assert f"init: {STUDENT}" in text and "danger_planes: 10" in text
    p = train_cli(["variant=fast_finetune", f"hydra.run.dir={tmp_path / 'bad'}"], tmp_path)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "init=<checkpoint> is required here" in lines[0]
    assert not (tmp_path / "bad").exists()
