"""``algo.reuse_acting_graph``: a model-free worker's loss reads the acting pass's trunk output (with its graph)
instead of running the trunk on the window again; the actions and the gradients are those of the option off.

The worker tests run :func:`pomrl.a3c.worker._work` in this process (no spawn) on a small synthetic env with
multi-step episodes (terminations and truncations inside the window, the bootstrap at its end), so the whole
worker path is covered: acting, the kept ``hidden``, the loss, the gradient push and the optimiser step between
windows."""

from __future__ import annotations

import multiprocessing as mp

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModuleBase
from train_helpers import compose_cfg

from pomrl.a3c import worker as worker_mod
from pomrl.a3c.config import config_differences, upgrade_saved_config, validate_train_config
from pomrl.a3c.shared import make_counters
from pomrl.models import ActingPolicy, make_actor_critic
from pomrl.objectives import a3c_loss, make_a3c_losses

NUM_ENVS, T_MAX, WINDOWS = 4, 5, 3


def make_chain_env(num_envs: int, seed: int, log: dict, masked: bool = False):
    """A batched torchrl env with the training keys and multi-step episodes: random observations (the env's own
    generator, so they do not depend on the actions), reward +1 for action 2 else a small random one, termination
    with probability 0.2 and truncation with probability 0.1 per step. Records the actions it is given in
    ``log["actions"]`` (and whether any game terminated / was truncated in ``log["ended"]``); ``masked``: emits
    an ``action_mask`` (Stop always allowed)."""
    from torchrl.data import Bounded, Categorical, Composite, Unbounded
    from torchrl.envs import EnvBase

    class ChainEnv(EnvBase):
        batch_locked = True

        def __init__(self):
            super().__init__(batch_size=torch.Size([num_envs]))
            B = (num_envs,)
            obs = {
                "observation": Bounded(0.0, 1.0, shape=(*B, 28, 8, 8), dtype=torch.float32),
                "episode_reward": Unbounded(shape=(*B, 1)),
                "outcome": Bounded(-1, 1, shape=(*B, 1), dtype=torch.int64),
                "suicide": Categorical(2, shape=(*B, 1), dtype=torch.bool),
            }
            if masked:
                obs["action_mask"] = Categorical(2, shape=(*B, 6), dtype=torch.bool)
            self.observation_spec = Composite(obs, shape=B)
            self.action_spec = Categorical(6, shape=B)
            self.reward_spec = Unbounded(shape=(*B, 1))
            self.gen = torch.Generator().manual_seed(seed)
            self.ret = torch.zeros(*B, 1)

        def _obs(self):
            B = self.batch_size
            out = {
                "observation": torch.rand(*B, 28, 8, 8, generator=self.gen),
                "episode_reward": self.ret.clone(),
                "outcome": self.ret.sign().long(),
                "suicide": torch.zeros(*B, 1, dtype=torch.bool),
            }
            if masked:
                mask = torch.rand(*B, 6, generator=self.gen) < 0.6
                mask[:, 0] = True
                out["action_mask"] = mask
            return TensorDict(out, batch_size=B)

        def _reset(self, td, **kwargs):
            reset = None if td is None else td.get("_reset", None)
            if reset is None:
                self.ret.zero_()
            else:
                self.ret[reset.reshape(-1)] = 0.0
            return self._obs()

        def _step(self, td):
            log["actions"].append(td["action"].clone())
            B = self.batch_size
            noise = 0.1 * torch.randn(*B, 1, generator=self.gen)
            r = torch.where(td["action"].unsqueeze(-1) == 2, 1.0, noise)
            self.ret += r
            term = torch.rand(*B, 1, generator=self.gen) < 0.2
            trunc = (torch.rand(*B, 1, generator=self.gen) < 0.1) & ~term
            log["ended"].append((bool(term.any()), bool(trunc.any())))
            out = self._obs()
            out.update({"reward": r, "done": term | trunc, "terminated": term, "truncated": trunc})
            return out

        def _set_seed(self, s):
            self.gen.manual_seed(int(s or 0))

    return ChainEnv()


class FakeDemonstrator(TensorDictModuleBase):
    """Stands in for the UCT demonstrator (no search, no numba): a random action (the global torch RNG, as the
    worker seeds it) that is also the "planner's" ``expert_action``."""

    def __init__(self):
        super().__init__()
        self.in_keys, self.out_keys = ["observation"], ["action", "expert_action", "planner_step", "mcts_rollouts"]

    def forward(self, td):
        a = torch.randint(0, 6, td.batch_size)
        td.set("action", a)
        td.set("expert_action", a.clone())
        td.set("planner_step", torch.ones(td.batch_size, dtype=torch.bool))
        td.set("mcts_rollouts", torch.zeros(td.batch_size, dtype=torch.int64))
        return td


def fake_demo_factory(cfg, seed, local_model):
    return FakeDemonstrator()


class RecordingSGD(torch.optim.SGD):
    """SGD that records the (pushed) gradients of every step. Not Adam: its first steps move every weight by
    about ``lr`` whatever the gradient's size, so float rounding in a near-zero gradient element would change
    the next window's weights by ``lr`` and the comparison would test Adam, not the loss."""

    def __init__(self, params, **kw):
        super().__init__(params, **kw)
        self.grads: list[list[torch.Tensor]] = []

    def step(self, closure=None):
        self.grads.append([p.grad.detach().clone() for g in self.param_groups for p in g["params"]])
        return super().step(closure)


class ListQueue(list):
    def put(self, msg):
        self.append(msg)


def run_worker_in_process(
    reuse: bool, is_demo: bool = False, masked: bool = False, dtype: str = "float32", collect: str = "loop"
):
    """``WINDOWS`` updates of one worker (``_work``) in this process, collecting with ``algo.collect=collect``;
    returns the env's actions, the pushed gradients of every update, the update logs and the ``hidden`` each
    ``a3c_loss`` call was given."""
    overrides = [
        f"algo.collect={collect}",
        f"env.num_envs={NUM_ENVS}",
        f"algo.t_max={T_MAX}",
        f"total_frames={WINDOWS * NUM_ENVS * T_MAX}",
        f"model.compute_dtype={dtype}",
        f"model.masked_actions={str(masked).lower()}",
        f"algo.reuse_acting_graph={str(reuse).lower()}",
        "algo.entropy_coeff=0.05",
    ]
    overrides += ["k=1", "workers=2"] if is_demo else ["k=0", "algo=a3c"]
    cfg = compose_cfg(*overrides)
    validate_train_config(cfg)
    torch.manual_seed(123)
    shared = make_actor_critic(cfg["model"])  # the same initial weights in every run
    optimizer = RecordingSGD(shared.parameters(), lr=0.05)
    log: dict = {"actions": [], "hidden": [], "ended": []}
    real_loss = worker_mod.a3c_loss

    def recording_loss(*args, **kwargs):
        log["hidden"].append(kwargs.get("hidden"))
        return real_loss(*args, **kwargs)

    spec = worker_mod.WorkerSpec(
        rank=0,
        is_demo=is_demo,
        seed=7,
        cfg=cfg,
        env_factory=lambda cfg, n, seed: make_chain_env(n, seed % 2**31, log, masked),
        demo_factory=fake_demo_factory if is_demo else None,
    )
    queue = ListQueue()
    counters = make_counters(mp.get_context("spawn"))
    worker_mod.a3c_loss, saved = recording_loss, worker_mod.a3c_loss
    try:
        worker_mod._work(spec, shared, optimizer, counters, queue, None)
    finally:
        worker_mod.a3c_loss = saved
    logs = [m[2][2] for m in queue if m[0] == "update"]
    assert len(logs) == len(optimizer.grads) == WINDOWS
    # the windows held terminations and truncations (the bootstrap paths of the loss)
    assert any(t for t, _ in log["ended"]) and any(t for _, t in log["ended"])
    return torch.stack(log["actions"]), optimizer.grads, logs, log["hidden"]


def assert_same_updates(off, on, tol=1e-4):
    """The same actions, and every update's gradient of every parameter within ``tol`` (relative to that
    parameter's largest gradient element: the t_max small backward passes sum the same terms in another order
    than the one batched pass, and a near-zero element, e.g. a conv bias's sum over positions, keeps only that
    rounding; measured here ~1e-6 of the parameter's scale)."""
    actions_off, grads_off, logs_off, _ = off
    actions_on, grads_on, logs_on, _ = on
    assert actions_off.shape == (WINDOWS * T_MAX, NUM_ENVS)
    assert torch.equal(actions_off, actions_on)  # the same seeded action stream
    for update_off, update_on in zip(grads_off, grads_on, strict=True):
        for a, b in zip(update_off, update_on, strict=True):  # every parameter
            torch.testing.assert_close(b, a, rtol=tol, atol=tol * a.abs().max().item())
    for lo, ln in zip(logs_off, logs_on):
        for key in ("objective", "critic", "entropy_bonus", "grad_norm"):
            assert ln[key] == pytest.approx(lo[key], rel=1e-4, abs=1e-6)


@pytest.mark.parametrize("masked", [False, True])
def test_model_free_worker_acts_and_pushes_the_same_with_the_option_on(masked):
    off = run_worker_in_process(False, masked=masked)
    on = run_worker_in_process(True, masked=masked)
    assert all(h is None for h in off[3])
    # the loss got the acting pass's hidden [B, T, hidden], attached to its graph
    assert all(h is not None and h.shape == (NUM_ENVS, T_MAX, 128) and h.grad_fn is not None for h in on[3])
    assert_same_updates(off, on)


def test_demonstrator_workers_ignore_the_option():
    off = run_worker_in_process(False, is_demo=True)
    on = run_worker_in_process(True, is_demo=True)
    assert all(h is None for h in on[3])  # the demonstrator's loss runs its own trunk pass
    assert_same_updates(off, on)
    assert all("imitation" in lg for lg in on[2])
    assert not worker_mod.reuses_acting_graph({"reuse_acting_graph": True}, is_demo=True)
    assert worker_mod.reuses_acting_graph({"reuse_acting_graph": True}, is_demo=False)
    assert not worker_mod.reuses_acting_graph({}, is_demo=False)
    assert worker_mod.reuses_acting_graph({"reuse_acting_graph": True, "collect": "collector"}, is_demo=False)
    validate_train_config(compose_cfg("algo.collect=collector"))  # the default (true) composes with the Collector


def test_the_torchrl_collector_path_reuses_the_acting_graph_too():
    """With ``algo.collect=collector`` the Collector's rollout calls the policy once per step of the window (its
    probing call when it is built is dropped): a model-free worker acts and pushes the same with the option on as
    off, and each loss got the window's ``hidden`` with its graph."""
    off = run_worker_in_process(False, collect="collector")
    on = run_worker_in_process(True, collect="collector")
    assert all(h is None for h in off[3])
    assert all(h is not None and h.shape == (NUM_ENVS, T_MAX, 128) and h.grad_fn is not None for h in on[3])
    assert_same_updates(off, on)


@pytest.mark.parametrize("reuse", [False, True])
def test_the_collector_path_acts_and_pushes_as_the_plain_loop(reuse):
    """``algo.collect=collector`` and ``loop`` give a model-free worker the same action stream (the Collector is
    built under a fork of the RNG) and the same gradients at every update."""
    loop = run_worker_in_process(reuse, collect="loop")
    collector = run_worker_in_process(reuse, collect="collector")
    assert_same_updates(loop, collector)


def test_kept_hidden_is_the_trunk_under_its_autocast():
    """The acting pass runs the trunk module itself, so under ``compute_dtype: bfloat16`` it runs under the same
    autocast as the loss pass: each kept step is exactly the trunk's output on that step's observations (same
    batch), and the stacked window agrees with the loss's one-pass trunk up to bf16 rounding across batch sizes."""
    torch.manual_seed(0)
    model = make_actor_critic({"compute_dtype": "bfloat16"})
    policy = ActingPolicy(model, keep_graph=True)
    plain = ActingPolicy(model)
    obs = torch.rand(NUM_ENVS, T_MAX, 28, 8, 8)
    with torch.no_grad():
        for t in range(T_MAX):
            torch.manual_seed(t)
            a = policy(TensorDict(observation=obs[:, t], batch_size=[NUM_ENVS]))["action"]
            torch.manual_seed(t)
            b = plain(TensorDict(observation=obs[:, t], batch_size=[NUM_ENVS]))["action"]
            assert torch.equal(a, b)
    hidden = policy.take_hidden()
    assert policy.kept == [] and hidden.requires_grad and hidden.dtype == torch.float32
    with torch.no_grad():
        for t in range(T_MAX):
            assert torch.equal(hidden[:, t], model.module[0].module(obs[:, t]))
        window = model.module[0](TensorDict(observation=obs, batch_size=[NUM_ENVS, T_MAX]))["hidden"]
    torch.testing.assert_close(hidden.detach(), window, atol=0.05, rtol=0.05)
    with pytest.raises(ValueError, match="no kept hidden"):
        policy.take_hidden()


def test_a3c_loss_refuses_a_hidden_of_another_shape():
    model = make_actor_critic({"compute_dtype": "float32"})
    batch = TensorDict(observation=torch.rand(2, 3, 28, 8, 8), batch_size=[2, 3])
    with pytest.raises(ValueError, match="does not fit the batch"):
        a3c_loss(make_a3c_losses(model), batch, is_demo=False, hidden=torch.zeros(3, 2, 128))


def test_the_option_validates_and_a_run_saved_before_it_resumes():
    cfg = compose_cfg()
    assert cfg["algo"]["reuse_acting_graph"] is True  # the default (measured faster, docs/training.md)
    validate_train_config(compose_cfg("algo.reuse_acting_graph=false"))
    validate_train_config(compose_cfg("k=1", "algo.reuse_acting_graph=true"))  # demonstrators ignore it
    # a run saved before the key (computed as false) resumes under today's default: the key changes how the same
    # gradients are computed, not what is learned, so it is resume-mutable (pomrl.a3c.config.RESUME_MUTABLE)
    old = {**cfg, "algo": {k: v for k, v in cfg["algo"].items() if k != "reuse_acting_graph"}}
    assert upgrade_saved_config(old)["algo"]["reuse_acting_graph"] is False
    assert config_differences(old, cfg) == [] and config_differences(upgrade_saved_config(old), cfg) == []
    flipped = {**cfg, "algo": {**cfg["algo"], "reuse_acting_graph": False, "lr": 1.0}}
    assert config_differences(flipped, cfg) == ["algo.lr"]  # only that key is mutable, not the rest of algo
