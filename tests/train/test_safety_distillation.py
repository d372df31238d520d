"""The safe-action distillation term (``algo.safety_coeff``) and the evaluation's ``eval_action_filter``."""

from __future__ import annotations

import pytest
import torch
from test_losses import random_window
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
    # the filtered policy's own gradient never reaches the masked logits; the safety term drives their mass to ~0
    # on these states (the policy-gradient term is off here: on a fixed batch of random rewards it diverges)
    teach = make_a3c_losses(model, {"safety_coeff": 1.0, "policy_coeff": 0.0, "entropy_coeff": 0.0})
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    for _ in range(100):
        opt.zero_grad()
        loss, logs = a3c_loss(teach, batch, is_demo=False)
        loss.backward()
        opt.step()
    assert logs["unsafe_mass"] < 0.02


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
