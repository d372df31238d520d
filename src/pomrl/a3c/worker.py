"""One Hogwild A3C worker process: its own env, a local model copy, rollouts of t_max steps, gradient pushes.

The worker function :func:`run_worker` is module-level so that ``spawn`` can pickle it by reference. A worker

1. builds its env (``num_envs`` games; batched inference is what makes few cores fast), its local model (sized from
   the env's specs) and its losses; a demonstrator worker (rank < k) also builds its ``UCTDemonstrator`` behaviour
   policy;
2. loops: copy the global weights into the local model; act ``t_max`` steps in every game (the policy samples;
   a demonstrator acts with the planner); compute the A3C loss (plus the imitation term on demonstrators) on
   the ``[num_envs, t_max]`` window (plus, with ``algo.demo_replay``, a replay term on a minibatch of the shared
   demonstration buffer, which demonstrators fill with their windows' planner decisions); backward; clip; point
   the shared parameters' grads at the local grads; step the shared Adam; count frames and episodes; report to
   the parent, with the update's loss terms and its phase times (``collect_s``: weight copy, acting / search and
   env steps; ``loss_s``: loss forward, backward and clipping, replay sampling included; ``push_s``: waiting for
   ``algo.lock_updates``, the gradient push and the shared Adam step; wall seconds); during the first
   ``algo.critic_warmup_frames`` global frames the loss is the critic's alone and only the value head learns (a
   fine-tuned student's untrained critic learns its values before the policy moves); with
   ``algo.reuse_acting_graph`` (model-free workers only, :func:`reuses_acting_graph`) the acting pass keeps the
   trunk's graph and the loss reads its ``hidden`` instead of running the trunk on the window again;
3. stops when the parent raises the stop flag or the global frame budget is spent.

Errors are reported to the parent as ``("error", rank, traceback)``; SIGINT is ignored (the parent handles
Ctrl-C and stops the workers through the stop flag).
"""

from __future__ import annotations

import contextlib
import signal
import sys
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.envs import EnvBase, ExplorationType, set_exploration_type

from ..models import ActingPolicy, make_actor_critic
from ..objectives import a3c_loss, loss_options, make_a3c_losses
from ..sim.constants import BOMB_ACTION
from .config import filter_leak_at, filter_leak_options
from .factories import needs_safe_mask
from .shared import SharedCounters, demo_share_weight, push_gradients

STEP_KEYS = ["observation", "action"]
NEXT_KEYS = ["observation", "reward", "done", "terminated", "truncated", "episode_reward", "outcome", "suicide"]
NEXT_KEYS += ["kill"]


@dataclass
class WorkerSpec:
    """What a worker needs besides the shared objects (picklable: plain config and module-level factories).

    ``env_factory(cfg, num_envs, seed) -> EnvBase``; ``demo_factory(cfg, seed, local_model) -> policy module``.
    """

    rank: int
    is_demo: bool
    seed: int
    cfg: dict[str, Any]
    env_factory: Callable[..., EnvBase]
    demo_factory: Callable[..., TensorDictModuleBase] | None = None
    demo_replay: Any = None  # the shared DemoReplay (algo.demo_replay > 0), else None


def worker_stream_seeds(seed: int) -> np.ndarray:
    """A worker's torch, env and demonstrator seeds (uint32 [3]) from its worker seed."""
    return np.random.SeedSequence(seed).generate_state(3)


def sync_local(local: nn.Module, shared: nn.Module) -> None:
    """Copy the global (shared) weights into the local model."""
    with torch.no_grad():
        for lp, gp in zip(local.parameters(), shared.parameters()):
            lp.copy_(gp)


def check_same_shapes(local: nn.Module, shared: nn.Module) -> None:
    """Refuse a local model (sized from the worker's env specs) whose parameters differ in shape from the shared
    model's (sized from the config in the parent), e.g. an env with another action count: a one-line ValueError."""
    for (name, lp), gp in zip(local.named_parameters(), shared.parameters(), strict=True):
        if lp.shape != gp.shape:
            raise ValueError(
                f"the worker's env specs size the model's {name} as {list(lp.shape)}, the shared model (sized from "
                f"the config) as {list(gp.shape)}"
            )


def step_keys(
    masked: bool, is_demo: bool, soft_target: bool = False, safe: bool = False, extra: tuple = ((), ())
) -> tuple[list, list]:
    """The root and ``next`` keys a window keeps (everything the loss and the episode statistics read);
    ``soft_target``: a demonstrator also keeps the root's ``mcts_visits`` / ``mcts_values``; ``safe``: the
    model's ``action_filter: safe`` reads ``safe_mask``. A demonstrator keeps ``planner_step`` (the imitation
    mask under ``demo.trigger: danger``) and ``mcts_rollouts``, and ``extra`` = (root, next) keys its
    ``window_logs`` reads."""
    root = list(STEP_KEYS) + (["action_mask"] if masked else []) + (["safe_mask"] if safe else [])
    if is_demo:
        root += ["expert_action", "planner_step", "mcts_rollouts"]
    if is_demo and soft_target:
        root += ["mcts_visits", "mcts_values"]
    root += [k for k in extra[0] if k not in root]
    return root, list(NEXT_KEYS) + [k for k in extra[1] if k not in NEXT_KEYS]


def reuses_acting_graph(algo: Mapping[str, Any], is_demo: bool) -> bool:
    """Whether a worker's loss reuses its acting pass's trunk graph (``algo.reuse_acting_graph``): model-free
    workers only, with either ``algo.collect`` (the Collector's rollout calls the policy once per step of the
    window, as the plain loop does); a demonstrator acts with the planner, so it has no acting trunk pass, and
    its loss runs the trunk as usual (the option is ignored there)."""
    return bool(algo.get("reuse_acting_graph", False)) and not is_demo


def collect_window(
    env: EnvBase, policy: TensorDictModuleBase, td: TensorDictBase, t_max: int, keys: list
) -> tuple[TensorDictBase, TensorDictBase]:
    """Act ``t_max`` steps in every game with ``env.step_and_maybe_reset``; returns the ``[B, t_max]`` window
    (time last) and the root TensorDict to continue from."""
    steps = []
    for _ in range(t_max):
        td = policy(td)
        td, td_next = env.step_and_maybe_reset(td)
        steps.append(td.select(*keys, strict=False))
        td = td_next
    return torch.stack(steps, dim=-1), td


class EpisodeTracker:
    """Per-game step counters and discounted returns; turns a window's done steps into the records of
    :data:`pomrl.a3c.metrics.EPISODE_FIELDS` (reward, outcome, suicide, length, kill, discounted return
    ``sum_t gamma^t r_t`` from the episode's first step; an env without ``kill`` counts none)."""

    def __init__(self, num_envs: int, gamma: float = 1.0) -> None:
        self.length = np.zeros(num_envs, dtype=np.int64)
        self.gamma = float(gamma)
        self.discount = np.ones(num_envs)  # gamma^t of each game's next step
        self.ret = np.zeros(num_envs)  # discounted return so far

    def records(self, batch: TensorDictBase) -> np.ndarray:
        done = batch.get(("next", "done")).reshape(batch.shape).numpy()
        reward = batch.get(("next", "episode_reward")).reshape(batch.shape).numpy()
        outcome = batch.get(("next", "outcome")).reshape(batch.shape).numpy()
        suicide = batch.get(("next", "suicide")).reshape(batch.shape).numpy()
        step_reward = batch.get(("next", "reward")).reshape(batch.shape).numpy()
        kill = batch.get(("next", "kill"), None)
        kill = np.zeros(batch.shape, bool) if kill is None else kill.reshape(batch.shape).numpy()
        out = []
        for t in range(batch.shape[1]):
            self.length += 1
            self.ret += self.discount * step_reward[:, t]
            self.discount *= self.gamma
            ended = done[:, t]
            if ended.any():
                for b in np.flatnonzero(ended):
                    rec = (reward[b, t], outcome[b, t], float(suicide[b, t]), self.length[b], float(kill[b, t]))
                    out.append((*rec, self.ret[b]))
                self.length[ended] = 0
                self.ret[ended] = 0.0
                self.discount[ended] = 1.0
        return np.array(out, dtype=np.float64).reshape(-1, 6)


def make_collector(env: EnvBase, policy: TensorDictModuleBase, frames_per_batch: int):
    """A single-process torchrl ``Collector`` over ``env`` (policy held by reference: weight copies into the local
    model are seen at once), endless. Without trajectory ids (``track_traj_ids=False``: the loss reads the done
    flags; updating the ids every step cost ~10% of the collection, docs/training.md "Throughput"). It is built
    under a fork of torch's RNG, so that the policy call the Collector makes to read the policy's outputs leaves
    the worker's action stream where the plain loop has it (the same actions, tested), and the ``hidden`` that
    call kept (an :class:`~pomrl.models.ActingPolicy` with ``keep_graph``) is dropped: it is not a window step."""
    from torchrl.collectors import Collector

    with torch.random.fork_rng(devices=[]):
        collector = Collector(
            env,
            policy,
            frames_per_batch=frames_per_batch,
            total_frames=-1,
            exploration_type=ExplorationType.RANDOM,
            auto_register_policy_transforms=False,
            track_traj_ids=False,
        )
    if isinstance(policy, ActingPolicy):
        policy.drop_hidden()
    return collector


def run_worker(spec: WorkerSpec, shared_model: nn.Module, optimizer, counters: SharedCounters, queue, lock) -> None:
    """The body of one worker process (see the module docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        _work(spec, shared_model, optimizer, counters, queue, lock)
    except BaseException:
        queue.put(("error", spec.rank, traceback.format_exc()))
        sys.exit(1)
    queue.put(("done", spec.rank, None))


def _work(spec: WorkerSpec, shared_model: nn.Module, optimizer, counters: SharedCounters, queue, lock) -> None:
    cfg = spec.cfg
    algo = cfg["algo"]
    torch.set_num_threads(int(cfg.get("threads_per_worker", 1)))
    seeds = worker_stream_seeds(spec.seed)
    torch.manual_seed(int(seeds[0]))
    num_envs = int(cfg["env"]["num_envs"])
    env = spec.env_factory(cfg, num_envs, int(seeds[1]))
    model = make_actor_critic(cfg["model"], observation_spec=env.observation_spec, action_spec=env.action_spec)
    check_same_shapes(model, shared_model)
    sync_local(model, shared_model)
    danger = spec.is_demo and cfg["demo"].get("trigger", "always") == "danger"
    losses = make_a3c_losses(model, algo, imitation_mask="planner_step" if danger else None)
    masked = bool(cfg["model"].get("masked_actions", False))
    safe = cfg["model"].get("action_filter", "none") == "safe"
    reuse = reuses_acting_graph(algo, spec.is_demo)  # algo.reuse_acting_graph (model-free workers)
    if spec.is_demo:
        behaviour = spec.demo_factory(cfg, int(seeds[2]), model)
    else:
        behaviour = ActingPolicy(model, masked=masked, safe=safe, keep_graph=reuse)
    window_logs = getattr(behaviour, "window_logs", None)  # the demonstrator's own figures of a window
    t_max = int(algo["t_max"])
    demo_share = float(algo.get("demo_share", 0.0) or 0.0)
    total_frames = int(cfg["total_frames"])
    max_norm = algo.get("max_grad_norm")
    extra = behaviour.window_keys() if hasattr(behaviour, "window_keys") else ((), ())
    soft = losses.imitation.target != "action"
    root_keys, next_keys = step_keys(masked, spec.is_demo, soft, needs_safe_mask(cfg), extra)
    replay = spec.demo_replay
    keys = root_keys + [("next", k) for k in next_keys]
    episodes = EpisodeTracker(num_envs, float(loss_options(algo)["gamma"]))
    warmup = int(algo.get("critic_warmup_frames", 0) or 0)  # only the value head learns for these global frames
    safety_start = int(algo.get("safety_start_frames", 0) or 0)  # the safety term is off for these global frames
    leak = filter_leak_options(algo)  # algo.filter_leak: the model-free workers open the filter on a share of steps
    use_collector = algo.get("collect", "loop") == "collector"
    if use_collector:
        collector = make_collector(env, behaviour, t_max * num_envs)
        batches = iter(collector)
    else:
        td = env.reset()
    queue.put(("ready", spec.rank, None))
    update_lock = lock if lock is not None else contextlib.nullcontext()
    try:
        while not counters.stop.is_set():
            t_start = time.perf_counter()
            sync_local(model, shared_model)
            if leak[0] > 0 and isinstance(behaviour, ActingPolicy):
                behaviour.leak = filter_leak_at(counters.frames.value, *leak)
            if use_collector:
                batch = next(batches).select(*keys, strict=False)
            else:
                with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
                    batch, td = collect_window(env, behaviour, td, t_max, keys)
            t_collected = time.perf_counter()
            replay_batch, replay_w = None, 0.0
            if replay is not None:
                if spec.is_demo:
                    replay.write(batch, losses.imitation.tensor_keys.mask)
                replay_batch, replay_w = replay.minibatch(counters.frames.value)
            hidden = behaviour.take_hidden() if reuse else None  # the acting pass's trunk output, with its graph
            warming = warmup > 0 and counters.frames.value < warmup
            loss, logs = a3c_loss(
                losses,
                batch,
                is_demo=spec.is_demo,
                replay=replay_batch,
                replay_weight=replay_w,
                hidden=hidden,
                critic_only=warming,
                safety=counters.frames.value >= safety_start,
            )
            if spec.is_demo and demo_share > 0:  # algo.demo_share: the paper's demonstrator share on few workers
                logs["demo_weight"] = demo_share_weight(demo_share, counters.demo_fraction())
                loss = loss * logs["demo_weight"]
            if window_logs is not None:
                logs.update(window_logs(batch))
            if replay is not None:
                logs["replay_fill"] = replay.fill
            if leak[0] > 0 and isinstance(behaviour, ActingPolicy):
                logs["filter_leak"] = behaviour.leak
            model.zero_grad(set_to_none=True)
            loss.backward()
            if max_norm:
                logs["grad_norm"] = float(nn.utils.clip_grad_norm_(model.parameters(), float(max_norm)))
            t_loss = time.perf_counter()
            with update_lock:
                push_gradients(model, shared_model)
                optimizer.step()
            t_pushed = time.perf_counter()
            logs.update(collect_s=t_collected - t_start, loss_s=t_loss - t_collected, push_s=t_pushed - t_loss)
            records = episodes.records(batch)
            frames = counters.add(batch.numel(), len(records), demo=spec.is_demo)
            logs["cpu_s"] = time.process_time()
            logs["bombs"] = int((batch.get("action") == BOMB_ACTION).sum())  # the behaviour actions
            queue.put(("update", spec.rank, (spec.is_demo, batch.numel(), logs, records)))
            if total_frames > 0 and frames >= total_frames:
                break
    finally:
        if use_collector:
            collector.shutdown()
        env.close()
