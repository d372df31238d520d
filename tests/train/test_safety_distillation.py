"""The safe-action distillation term (``algo.safety_coeff``) and the evaluation's ``eval_action_filter``."""

from __future__ import annotations

import pytest
import torch
from test_losses import fit_on_batch, random_window
from train_helpers import TINY, compose_cfg

from pomrl.a3c.config import validate_train_config
from pomrl.a3c.factories import needs_safe_mask
from pomrl.models import make_actor_critic
from pomrl.objectives import a3c_loss, loss_options, make_a3c_losses
from pomrl.objectives.a3c import safety_loss


def _safe_window(seed: int = 0):
    batch = random_window(B=4, T=5, seed=seed)
    g = torch.Generator().manual_seed(seed + 1)
    safe = torch.rand(*batch.batch_size, 6, generator=g) < 0.5
    safe[..., 0] = True  # never empty (Stop stands for the filter's fallback)
    for key in ("action", "expert_action"):  # the filtered behaviour and planner only take safe actions
        safe.scatter_(-1, batch[key].unsqueeze(-1), True)
    batch.set("safe_mask", safe)
    return batch


def test_safety_term_is_the_log_of_the_unmasked_policy_mass_on_safe_actions():
    torch.manual_seed(0)
    model = make_actor_critic({"action_filter": "safe", "compute_dtype": "float32"})
    batch = _safe_window()
    losses = make_a3c_losses(model, {"safety_coeff": 0.5})
    hidden = losses.trunk(batch.copy())
    term, unsafe = safety_loss(losses, hidden)
    logits = model.get_policy_head().module[0](hidden.copy()).get("logits")  # unmasked
    p = torch.softmax(logits, -1)
    mass = (p * batch["safe_mask"]).sum(-1)
    assert term.item() == pytest.approx(-mass.log().mean().item(), rel=1e-5)
    assert unsafe.item() == pytest.approx((1 - mass).mean().item(), rel=1e-5)
    # all actions safe: nothing to teach
    hidden.set("safe_mask", torch.ones_like(batch["safe_mask"]))
    assert safety_loss(losses, hidden)[0].item() == pytest.approx(0.0, abs=1e-6)


def test_a3c_loss_adds_the_weighted_term_on_every_worker_and_it_removes_the_unsafe_mass():
    torch.manual_seed(0)
    model = make_actor_critic({"action_filter": "safe", "compute_dtype": "float32"})
    batch = _safe_window(3)
    off = make_a3c_losses(model)
    on = make_a3c_losses(model, {"safety_coeff": 2.0})
    for is_demo in (False, True):
        base, logs0 = a3c_loss(off, batch, is_demo=is_demo)
        total, logs = a3c_loss(on, batch, is_demo=is_demo)
        assert "safety" not in logs0 and logs["unsafe_mass"] > 0.2
        assert total.item() == pytest.approx(base.item() + logs["safety"], rel=1e-5)
        # before algo.safety_start_frames the worker passes safety=False: the term and its logs are left out
        held, logs_held = a3c_loss(on, batch, is_demo=is_demo, safety=False)
        assert "safety" not in logs_held and "unsafe_mass" not in logs_held
        assert held.item() == pytest.approx(base.item(), rel=1e-6)
    # the filtered policy's own gradient never reaches the masked logits; the safety term drives their mass to ~0
    # on these states (the policy-gradient term is off here: on a fixed batch of random rewards it diverges)
    teach = make_a3c_losses(model, {"safety_coeff": 1.0, "policy_coeff": 0.0, "entropy_coeff": 0.0})
    logs = fit_on_batch(teach, batch, model.parameters(), steps=100, lr=3e-3)
    assert logs["unsafe_mass"] < 0.02


def test_unsafe_hinge_is_zero_past_the_margin_and_pushes_only_offending_unsafe_logits():
    from pomrl.objectives import unsafe_hinge

    safe = torch.tensor([[True, True, False, False, False, False]])
    logits = torch.tensor([[0.0, 0.0, -20.0, -20.0, -20.0, -20.0]], requires_grad=True)
    assert unsafe_hinge(logits, safe, 10.0).item() == 0.0  # every unsafe logit 20 below lse_safe = log 2
    logits = torch.tensor([[0.0, 0.0, 1.0, -20.0, -20.0, -5.0]], requires_grad=True)
    lse = float(torch.tensor(2.0).log())
    h = unsafe_hinge(logits, safe, 10.0)
    assert h.item() == pytest.approx((1.0 - lse + 10.0) + (-5.0 - lse + 10.0), rel=1e-6)
    h.backward()
    g = logits.grad[0]
    assert g[2].item() == pytest.approx(1.0) and g[5].item() == pytest.approx(1.0)  # not shrinking with p
    assert g[3].item() == 0.0 and g[4].item() == 0.0  # already past the margin
    assert g[0].item() == pytest.approx(-1.0) and g[1].item() == pytest.approx(-1.0)  # safe ones rise
    # detach_safe (algo.safety_detach_safe): the same value, but the safe logits get no gradient
    logits.grad = None
    h2 = unsafe_hinge(logits, safe, 10.0, detach_safe=True)
    assert h2.item() == pytest.approx(h.item())
    h2.backward()
    g = logits.grad[0]
    assert g[0].item() == 0.0 and g[1].item() == 0.0
    assert g[2].item() == pytest.approx(1.0) and g[5].item() == pytest.approx(1.0) and g[3].item() == 0.0


def test_safety_margin_switches_the_term_to_the_hinge_and_it_holds_the_margin():
    from pomrl.objectives import unsafe_hinge

    torch.manual_seed(0)
    model = make_actor_critic({"action_filter": "none", "compute_dtype": "float32"})
    batch = _safe_window(7)
    losses = make_a3c_losses(model, {"safety_coeff": 1.0, "safety_margin": 4.0})
    hidden = losses.trunk(batch.copy())
    term, unsafe = safety_loss(losses, hidden)
    logits = model.get_policy_head().module[0](hidden.copy()).get("logits")
    assert term.item() == pytest.approx(unsafe_hinge(logits, batch["safe_mask"], 4.0).item(), rel=1e-6)
    assert term.item() > 0 and unsafe.item() > 0.2
    teach = make_a3c_losses(
        model, {"safety_coeff": 1.0, "safety_margin": 4.0, "policy_coeff": 0.0, "entropy_coeff": 0.0}
    )
    logs = fit_on_batch(teach, batch, model.parameters(), steps=150, lr=3e-3)
    assert logs["safety"] < 0.05
    # the margin holds: every unsafe action at most ~exp(-4) of the safe mass
    assert logs["unsafe_mass"] < 5 * float(torch.tensor(-4.0).exp()) * 1.2
    with pytest.raises(ValueError, match="algo.safety_margin must be >= 0"):
        loss_options({"safety_margin": -1.0})
    with pytest.raises(ValueError, match="algo.safety_margin > 0 needs algo.safety_coeff > 0"):
        loss_options({"safety_margin": 10.0})
    with pytest.raises(ValueError, match="algo.safety_detach_safe=true shapes the hinge: it needs algo.safety_m"):
        loss_options({"safety_coeff": 1.0, "safety_detach_safe": True})
    with pytest.raises(ValueError, match="algo.safety_detach_safe must be true | false, got 'yes'"):
        loss_options({"safety_coeff": 1.0, "safety_margin": 10.0, "safety_detach_safe": "yes"})
    detached = make_a3c_losses(model, {"safety_coeff": 1.0, "safety_margin": 4.0, "safety_detach_safe": True})
    same = safety_loss(detached, hidden)[0].item() == pytest.approx(safety_loss(losses, hidden)[0].item())
    assert detached.safety_detach_safe and same  # the same value; only its gradient differs


def test_safety_options_validate_and_switch_on_the_safe_mask():
    with pytest.raises(ValueError, match="algo.safety_coeff must be >= 0"):
        loss_options({"safety_coeff": -1.0})
    cfg = compose_cfg(*TINY)
    assert not needs_safe_mask(cfg)
    cfg["algo"]["safety_coeff"] = 1.0
    assert needs_safe_mask(cfg)  # the term reads safe_mask even when the policy does not filter
    validate_train_config(cfg)
    cfg["eval_action_filter"] = "unsafe"
    with pytest.raises(ValueError, match="eval_action_filter must be null"):
        validate_train_config(cfg)


def test_safety_net_learns_the_mask_with_its_own_parameters_only():
    from pomrl.models.actor_critic import learned_safe_mask

    torch.manual_seed(0)
    model = make_actor_critic({"action_filter": "safe", "compute_dtype": "float32", "safety_net": True})
    assert any(k.startswith("safety_net.") for k in model.state_dict())
    batch = _safe_window(5)
    # a learnable rule: action a is safe iff observation plane a is positive at cell (0, 0)
    batch.set("safe_mask", batch["observation"][..., :6, 0, 0] > 0.5)
    teach = make_a3c_losses(model, {"safety_net_coeff": 1.0, "policy_coeff": 0.0, "entropy_coeff": 0.0})
    loss, logs = a3c_loss(teach, batch, is_demo=False)
    loss.backward()
    grads = {n: p.grad for n, p in model.named_parameters()}
    only = make_a3c_losses(
        model, {"safety_net_coeff": 1.0, "policy_coeff": 0.0, "value_coeff": 0.0, "entropy_coeff": 0.0}
    )
    model.zero_grad(set_to_none=True)
    a3c_loss(only, batch, is_demo=False)[0].backward()
    for name, p in model.named_parameters():  # the BCE reaches the safety net and nothing else
        assert (p.grad is not None and p.grad.abs().sum() > 0) == name.startswith("safety_net."), name
    assert {"safety_net_bce", "safety_net_miss", "safety_net_block"} <= set(logs) and grads
    logs = fit_on_batch(only, batch, model.safety_net.parameters(), steps=200, lr=3e-3)
    assert logs["safety_net_miss"] < 0.02 and logs["safety_net_block"] < 0.02
    mask = learned_safe_mask(model.safety_net(batch.copy())["safety_logits"])
    assert mask.any(-1).all()
    assert (mask == batch["safe_mask"]).float().mean() > 0.97


def test_learned_filter_options_are_validated():
    from pomrl.models import model_options

    with pytest.raises(ValueError, match="needs a model with model.safety_net=true"):
        model_options({"action_filter": "learned"})
    with pytest.raises(ValueError, match="needs a model with model.safety_net=true"):
        make_a3c_losses(make_actor_critic(), {"safety_net_coeff": 1.0})
    with pytest.raises(ValueError, match="safety_threshold must be a number in"):
        model_options({"safety_threshold": 1.0})
    cfg = compose_cfg(*TINY, "eval_action_filter=learned")
    with pytest.raises(ValueError, match="eval_action_filter=learned needs model.safety_net=true"):
        validate_train_config(cfg)
    cfg = compose_cfg(*TINY, "model.action_filter=learned", "model.safety_net=true")
    with pytest.raises(ValueError, match="model.action_filter=learned is an acting filter"):
        validate_train_config(cfg)


def test_filter_leak_schedule_and_validation():
    from pomrl.a3c.config import filter_leak_at

    assert filter_leak_at(500, 1.0, 1000, 2000) == 0.0
    assert filter_leak_at(2000, 1.0, 1000, 2000) == pytest.approx(0.5)
    assert filter_leak_at(9000, 0.8, 1000, 2000) == pytest.approx(0.8)
    assert filter_leak_at(1000, 0.3, 1000, 0) == pytest.approx(0.3)  # no ramp: a step
    assert filter_leak_at(10**9, 0.0, 0, 0) == 0.0
    with pytest.raises(ValueError, match="needs model.action_filter=safe"):
        validate_train_config(compose_cfg(*TINY, "algo.filter_leak=0.5"))
    with pytest.raises(ValueError, match=r"algo.filter_leak must be in \[0, 1\]"):
        validate_train_config(compose_cfg(*TINY, "algo.filter_leak=1.5", "model.action_filter=safe", "k=0"))


def test_an_open_filter_step_acts_unfiltered_and_records_the_mask_it_acted_with():
    from tensordict import TensorDict

    from pomrl.models import ActingPolicy

    torch.manual_seed(0)
    model = make_actor_critic({"action_filter": "safe", "compute_dtype": "float32"})
    n = 4000
    safe = torch.zeros(n, 6, dtype=torch.bool)
    safe[:, 0] = True  # only Stop is safe
    td = TensorDict({"observation": torch.rand(n, 28, 8, 8), "safe_mask": safe}, batch_size=[n])
    policy = ActingPolicy(model, safe=True)
    out = policy(td.clone())
    assert (out["action"] == 0).all() and torch.equal(out["safe_mask"], safe)  # closed: the filter holds
    policy.leak = 0.25
    out = policy(td.clone())
    opened = out["safe_mask"].all(-1)
    assert 0.2 < opened.float().mean() < 0.3  # about a quarter of the steps act unfiltered
    assert torch.equal(out["safe_mask"][~opened], safe[~opened]) and (out["action"][~opened] == 0).all()
    assert (out["action"][opened] != 0).float().mean() > 0.5  # the open steps sample the whole softmax
