"""The student head (``model.student_head``, ``algo.student_coeff``, ``eval_head`` / pomrl.evaluate's ``head``):
a second policy head that learns, online, to act like the filtered policy without the filter."""

from __future__ import annotations

import os

import pytest
import torch
from test_losses import fit_on_batch
from test_safety_distillation import _safe_window
from train_helpers import TINY, compose_cfg

from pomrl.a3c.config import validate_train_config
from pomrl.a3c.factories import needs_safe_mask
from pomrl.models import make_actor_critic
from pomrl.models.actor_critic import POLICY_LOGITS_KEY, STUDENT_HEAD_KEY, student_as_policy
from pomrl.objectives import a3c_loss, loss_options, make_a3c_losses
from pomrl.objectives.a3c import student_loss, unsafe_hinge

FILTERED_STUDENT = {"action_filter": "safe", "student_head": True, "compute_dtype": "float32"}


def test_student_loss_is_the_cross_entropy_to_the_filtered_policy_plus_the_hinge():
    torch.manual_seed(0)
    model = make_actor_critic(FILTERED_STUDENT)
    batch = _safe_window(2)
    losses = make_a3c_losses(model, {"student_coeff": 0.5, "student_margin": 6.0})
    hidden = losses.trunk(batch.copy())
    term, logs = student_loss(losses, hidden)
    teacher = model.get_policy_head().module[0](hidden.copy()).get("logits")
    teacher = torch.softmax(teacher.masked_fill(~batch["safe_mask"], float("-inf")), -1)  # the acting policy
    student = model.student_head(hidden.copy()).get("student_logits")
    ce = -(teacher * torch.log_softmax(student, -1)).sum(-1).mean()
    hinge = unsafe_hinge(student, batch["safe_mask"], 6.0)
    assert term.item() == pytest.approx((ce + hinge).item(), rel=1e-5)
    assert logs["student_ce"] == pytest.approx(ce.item(), rel=1e-5)
    assert logs["student_hinge"] == pytest.approx(hinge.item(), rel=1e-5)
    unsafe = (torch.softmax(student, -1) * ~batch["safe_mask"]).sum(-1).mean()
    assert logs["student_unsafe_mass"] == pytest.approx(unsafe.item(), rel=1e-5)
    # the total adds the weighted term, on model-free and demonstrator workers alike
    base = make_a3c_losses(model)
    for is_demo in (False, True):
        total, all_logs = a3c_loss(losses, batch, is_demo=is_demo)
        assert total.item() == pytest.approx(
            a3c_loss(base, batch, is_demo=is_demo)[0].item() + 0.5 * term.item(), rel=1e-5
        )
        assert all_logs["student_ce"] == pytest.approx(ce.item(), rel=1e-5)


def test_the_term_moves_the_student_head_and_the_trunk_never_the_teachers_head():
    torch.manual_seed(0)
    model = make_actor_critic(FILTERED_STUDENT)
    batch = _safe_window(4)
    losses = make_a3c_losses(model, {"student_coeff": 1.0})
    term, _ = student_loss(losses, losses.trunk(batch.copy()))
    term.backward()
    policy = model.get_policy_head().module[0].module
    assert policy.weight.grad is None or policy.weight.grad.abs().max() == 0  # the teacher's target is detached
    assert model.student_head.module.weight.grad.abs().max() > 0
    assert model.module[0].module.layers[2].weight.grad.abs().max() > 0  # the trunk learns the student's features
    # alone on one batch, the term makes the student copy the filtered policy and drop the unsafe actions
    model.zero_grad(set_to_none=True)
    opts = {"student_coeff": 1.0, "student_margin": 4.0, "policy_coeff": 0.0, "entropy_coeff": 0.0}
    teach = make_a3c_losses(model, opts)
    before = student_loss(teach, teach.trunk(batch.copy()))[1]
    logs = fit_on_batch(teach, batch, model.parameters(), steps=150, lr=3e-3)
    assert logs["student_unsafe_mass"] < 5 * float(torch.tensor(-4.0).exp()) * 1.2 < before["student_unsafe_mass"]
    assert logs["student_agreement"] > before["student_agreement"]


def test_student_as_policy_plays_the_student_head_with_no_filter():
    torch.manual_seed(0)
    cfg = {**FILTERED_STUDENT, "danger_planes": 0}
    model = make_actor_critic(cfg)
    weights, plain_cfg = student_as_policy(model.state_dict(), cfg)
    assert plain_cfg["student_head"] is False and plain_cfg["action_filter"] == "none"
    assert not any(k.startswith(STUDENT_HEAD_KEY) for k in weights)
    plain = make_actor_critic(plain_cfg)
    plain.load_state_dict(weights)  # strict: exactly the keys of a network without a student head
    batch = _safe_window(5)
    hidden = model.module[0](batch.copy())
    want = model.student_head(hidden.copy()).get("student_logits")
    got = plain.get_policy_head().module[0](plain.module[0](batch.copy())).get("logits")
    torch.testing.assert_close(got, want)
    assert torch.equal(weights[POLICY_LOGITS_KEY + "bias"], model.student_head.module.bias.detach())
    with pytest.raises(ValueError, match="head=student needs a network trained with model.student_head=true"):
        student_as_policy(make_actor_critic({}).state_dict(), {})


def test_a_student_with_its_own_trunk_moves_only_itself():
    """``model.student_trunk: separate``: the student's term gives a gradient to the student's own trunk and layer
    and to no parameter of the teacher (trunk, policy head, critic), so the acting policy learns as without it."""
    torch.manual_seed(0)
    model = make_actor_critic({**FILTERED_STUDENT, "student_trunk": "separate"})
    assert model.student_head.in_keys == ["observation"]
    batch = _safe_window(4)
    losses = make_a3c_losses(model, {"student_coeff": 1.0})
    term, logs = student_loss(losses, losses.trunk(batch.copy()))
    term.backward()
    for name, param in model.named_parameters():
        moved = param.grad is not None and param.grad.abs().max() > 0
        assert moved == name.startswith(STUDENT_HEAD_KEY), name
    assert 0 < logs["student_unsafe_mass"] < 1


@pytest.mark.parametrize("critic", ["shared", "separate"])
def test_student_as_policy_with_its_own_trunk_plays_the_student_and_keeps_the_runs_value(critic):
    torch.manual_seed(0)
    cfg = {**FILTERED_STUDENT, "student_trunk": "separate", "critic": critic}
    model = make_actor_critic(cfg)
    weights, plain_cfg = student_as_policy(model.state_dict(), cfg)
    assert plain_cfg["student_head"] is False and plain_cfg["action_filter"] == "none"
    assert plain_cfg["critic"] == "separate" and plain_cfg["student_trunk"] == "shared"
    plain = make_actor_critic(plain_cfg)
    plain.load_state_dict(weights)  # strict
    batch = _safe_window(5)
    want = model.student_head(batch.copy()).get("student_logits")
    got = plain.get_policy_operator()(batch.copy()).get("logits")
    torch.testing.assert_close(got, want)
    value = model.get_value_operator()(batch.copy()).get("state_value")
    torch.testing.assert_close(plain.get_value_operator()(batch.copy()).get("state_value"), value)


def test_student_options_validate():
    with pytest.raises(ValueError, match="algo.student_coeff must be >= 0"):
        loss_options({"student_coeff": -1.0})
    with pytest.raises(ValueError, match="algo.student_coeff > 0 needs a model with model.student_head=true"):
        make_a3c_losses(make_actor_critic({}), {"student_coeff": 1.0})
    with pytest.raises(ValueError, match="model.student_head must be true | false"):
        make_actor_critic({"student_head": "yes"})
    with pytest.raises(ValueError, match="model.student_trunk=separate is the student's trunk: it needs model.stu"):
        make_actor_critic({"student_trunk": "separate"})
    with pytest.raises(ValueError, match=r"model.student_trunk must be one of \['shared', 'separate'\], got 'own'"):
        make_actor_critic({"student_head": True, "student_trunk": "own"})
    cfg = compose_cfg(*TINY)
    assert not needs_safe_mask(cfg)
    cfg["algo"]["student_coeff"] = 1.0
    assert needs_safe_mask(cfg)  # the student's hinge reads safe_mask even where the policy does not filter
    cfg = compose_cfg(*TINY, "eval_head=student")
    with pytest.raises(ValueError, match="eval_head=student needs model.student_head=true"):
        validate_train_config(cfg)
    with pytest.raises(ValueError, match="eval_head must be policy | student, got 'teacher'"):
        validate_train_config(compose_cfg(*TINY, "eval_head=teacher"))


def test_a_student_run_evaluates_its_student_and_pomrl_evaluate_replays_it(tmp_path):
    """A tiny run with the student head evaluates the student (no filter) and says so in eval.json; the command
    it writes replays the same numbers from the checkpoint."""
    import json
    import subprocess
    import sys

    from pomrl.a3c.runner import run_training
    from pomrl.checkpoint import load_policy

    overrides = [*TINY, "k=0", "model.action_filter=safe", "model.student_head=true", "algo.student_coeff=1.0"]
    cfg = compose_cfg(*overrides, "eval_head=student", "total_frames=400", "eval_modes=[sample]")
    validate_train_config(cfg)
    res = run_training(cfg, tmp_path, stream=open(os.devnull, "w"))
    assert res.status == "finished", res.error
    entry = json.loads((tmp_path / "eval.json").read_text())
    assert entry["head"] == "student" and entry["action_filter"] == "none"
    command = entry["sample"]["command"]
    assert command.endswith(" head=student") and "action_filter" not in command
    out = tmp_path / "replay"
    args = command.split()[3:] + [f"hydra.run.dir={out}", "log_every=0"]
    p = subprocess.run([sys.executable, "-m", "pomrl.evaluate", *args], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    replay = json.loads((out / "eval.json").read_text())
    assert replay["head"] == "student" and replay["action_filter"] == "none"
    for key in ("W", "L", "T", "mean_reward"):
        assert replay["summary"][key] == entry["sample"][key], key
    assert not load_policy(tmp_path, head="student").safe
    with pytest.raises(ValueError, match="head must be policy | student, got 'x'"):
        load_policy(tmp_path, head="x")

    # shipping the run ships its student, as the plain network that plays it (no filter, no head= needed)
    from pomrl.checkpoint import KINDS, load_checkpoint
    from pomrl.ship import ship

    card = json.loads(ship(tmp_path, "student", out=tmp_path / "models", log=lambda *_: None).read_text())
    assert card["source"]["head"] == "student" and card["eval"]["head"] == "student"
    assert card["eval"]["sample"]["mean_reward"] == entry["sample"]["mean_reward"]  # the run's own evaluation
    command = card["eval"]["sample"]["command"]
    assert "head=" not in command and "action_filter" not in command and "models/student.pt" in command
    shipped = load_checkpoint(tmp_path / "models" / "student.pt", kinds=tuple(KINDS))
    final = load_checkpoint(tmp_path / "final.pt")
    want, want_cfg = student_as_policy(final["model"], final["config"]["model"])
    assert shipped["config"]["model"] == want_cfg and shipped["config"]["eval_head"] == "policy"
    assert shipped["config"]["algo"]["student_coeff"] == 0.0 and final["config"]["algo"]["student_coeff"] > 0
    validate_train_config(shipped["config"])  # a valid config as it stands: no student term without a student head
    assert want_cfg["action_filter"] == "none" and not want_cfg["student_head"]
    assert shipped["model"].keys() == want.keys()
    assert all(torch.equal(shipped["model"][k], want[k]) for k in want)
    assert not load_policy(tmp_path / "models" / "student.pt").safe
    with pytest.raises(ValueError, match="head must be policy | student, got 'x'"):  # checked before any file is read
        load_policy(tmp_path / "missing", head="x")
