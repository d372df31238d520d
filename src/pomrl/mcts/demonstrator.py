"""The UCT demonstrator as a TorchRL policy: a pure function of the TensorDict's game state.

``UCTDemonstrator`` reads ``state`` (int16 ``[B, S]``) and ``seat`` (int64 ``[B]``), runs one UCT search per game
(:class:`pomrl.mcts.uct.UCTSearch`) and writes ``action`` and ``expert_action`` (int64 ``[B]``), ``mcts_visits``
(float32 ``[B, 6]``, root visit counts summing to the move's rollouts) and ``mcts_values`` (float32 ``[B, 6]``,
mean value of each root action from the searcher's view), ``planner_step`` (bool ``[B]``) and ``mcts_rollouts``
(int64 ``[B]``); the research options (``trigger``, ``budget``, ``action_filter``, a learned opponent model) are
in the class docstring and ``docs/mcts.md``. With an ``actor`` it first runs the actor on the TensorDict (so its
logits / log-probs are there for the imitation loss and for logging), keeps the actor's own sampled action under
``actor_action``, and then overwrites ``action`` with the planner's move (except with ``acting="learner"``, where
the actor's action is played and the planner's move is only ``expert_action``).

A control without search (``planner="safe_random"``): the move is a uniform draw among the actions the safe filter
keeps (:func:`pomrl.agents.safe_random.safe_action_mask_batch`, the UCT root filter's set), one numpy draw per game
from the demonstrator's seed; ``mcts_visits`` is then that uniform distribution, ``mcts_values`` and
``mcts_rollouts`` are 0. It asks whether a planner's labels give more than "any safe action, bombing included".

Network-biased rollouts (PI-A3C-NN): ``rollout_policy`` is a callable ``(states [n, S] int16, seats [n] int64) ->
probs [n, 6]`` (numpy or torch). The search calls it once per iteration on the batch of leaf states just expanded
(one call with up to ``B`` states), and the searcher's actions in that iteration's rollout are drawn from those
probabilities; the opponent stays uniformly random. :func:`make_network_rollout_policy` builds such a callable
from a policy network (features from :mod:`pomrl.features`, softmax of its logits).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase

from ..agents.memory import MEMORY_SIZE
from ..agents.safe_random import safe_action_mask_batch
from ..sim.constants import A_AMMO, A_BLAST, A_KICK, AGENT_FIELDS, NUM_ACTIONS, OFF_AGENTS
from .budget import AdaptiveBudget
from .danger import is_danger_batch
from .uct import DEFAULT_C, DEFAULT_DEPTH, ROLLOUT_SELF, UCTSearch

OUT_KEYS = ["action", "expert_action", "mcts_visits", "mcts_values", "planner_step", "mcts_rollouts"]
TRIGGERS = ("always", "danger")
BUDGETS = ("fixed", "adaptive")
ACTINGS = ("planner", "learner")
PLANNERS = ("uct", "safe_random")
#: ``demo.rollout_policy``: the searcher's own rollout moves (:data:`pomrl.mcts.uct.ROLLOUT_SELF`), or ``network``
#: (PI-A3C-NN: the worker's policy head biases them)
ROLLOUT_POLICIES = (*ROLLOUT_SELF, "network")


class UCTDemonstrator(TensorDictModuleBase):
    """Behaviour policy of a demonstrator worker: UCT on ``td["state"]`` for the player ``td["seat"]``.

    Args: ``rollouts`` (iterations per move; paper 75 or 150), ``depth`` (max depth from the root; paper 25),
    ``c`` (UCB1 constant; paper sqrt(2)), ``tie_mode`` (``paper`` | ``reference``, the reward the search backs up
    for ties), ``seed`` (the search streams; slot ``b`` of the batch owns stream ``b``), ``rollout_policy``
    (optional, see the module docstring), ``actor`` (optional TensorDictModule run first), ``opponent`` /
    ``rollout_opponent`` (the opponent model in the search, :class:`pomrl.mcts.UCTSearch`; ``learned`` trains
    one online, :meth:`window_logs`), ``trigger`` (``always``: the planner acts on every game, the paper;
    ``danger``: only on the games where :func:`pomrl.mcts.danger.is_danger` holds, the ``actor``'s sampled action
    elsewhere), ``budget`` (``fixed``: ``rollouts`` per move; ``adaptive``: :class:`pomrl.mcts.budget.AdaptiveBudget`
    with ``adaptive_ratio``), ``action_filter`` (``none`` | ``safe``: the root of the search keeps only safe
    actions), ``opp_model_lr`` / ``opp_model_steps`` (the learned opponent model's Adam learning rate and steps per
    window), ``acting`` (``planner``: the planner's move is played, the paper; ``learner``: the ``actor``'s
    sampled action is played on every game and the planner's move is only the label, DAgger's way of putting the
    labels on the states the learner itself visits; ``expert_action`` stays the planner's move), ``planner``
    (``uct``: the search, the paper; ``safe_random``: the control of the module docstring, no search),
    ``rollout_self`` (``random``: the searcher's own rollout moves are uniform, the paper; ``safe_random``: safe
    rollouts, its moves drawn as safe_random draws them; :class:`pomrl.mcts.UCTSearch`), ``tie_break`` (``first``:
    the robust child's ties go to the lowest action, as in every earlier search; ``random``: a uniform draw among
    them).

    Writes ``planner_step`` (bool ``[B]``, the games the planner acted on) and ``mcts_rollouts`` (int64 ``[B]``,
    each game's rollouts this move, 0 where the planner did not act); on non-planner games ``expert_action`` is the
    actor's action (masked out of the imitation loss by ``planner_step``) and ``mcts_visits`` / ``mcts_values``
    are 0.
    """

    def __init__(
        self,
        rollouts: int = 75,
        depth: int = DEFAULT_DEPTH,
        c: float = DEFAULT_C,
        tie_mode: str = "paper",
        seed: int = 0,
        rollout_policy: Callable | None = None,
        actor: TensorDictModuleBase | None = None,
        opponent: str = "random",
        rollout_opponent: str | None = None,
        trigger: str = "always",
        budget: str = "fixed",
        action_filter: str = "none",
        adaptive_ratio: float = 4.0,
        opp_model_lr: float = 1e-2,
        opp_model_steps: int = 4,
        acting: str = "planner",
        planner: str = "uct",
        rollout_self: str = "random",
        tie_break: str = "first",
    ):
        super().__init__()
        if planner not in PLANNERS:
            raise ValueError(f"planner: expected one of {list(PLANNERS)}, got {planner!r}")
        if acting not in ACTINGS:
            raise ValueError(f"acting: expected one of {list(ACTINGS)}, got {acting!r}")
        if acting == "learner" and actor is None:
            raise ValueError("acting=learner needs an actor: the policy that plays while the planner labels")
        if trigger not in TRIGGERS:
            raise ValueError(f"trigger: expected one of {list(TRIGGERS)}, got {trigger!r}")
        if budget not in BUDGETS:
            raise ValueError(f"budget: expected one of {list(BUDGETS)}, got {budget!r}")
        if trigger == "danger" and actor is None:
            raise ValueError("trigger=danger needs an actor: the policy that acts on the quiet games")
        self.trigger, self.budget, self.acting, self.planner = trigger, budget, acting, planner
        self._safe_mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
        self._safe_rng = np.random.default_rng(seed)
        self.controller = AdaptiveBudget(rollouts, adaptive_ratio) if budget == "adaptive" else None
        self.learner = None
        if "learned" in (opponent, rollout_opponent):
            from .opponent_learner import OpponentModelLearner

            self.learner = OpponentModelLearner(lr=opp_model_lr, steps=opp_model_steps, seed=seed)
        self.search = UCTSearch(
            rollouts,
            depth,
            c,
            tie_mode,
            seed,
            _numpy_policy(rollout_policy),
            opponent=opponent,
            rollout_opponent=rollout_opponent,
            action_filter=action_filter,
            opponent_weights=self.learner.weights if self.learner is not None else None,
            max_rollouts=self.controller.cap if self.controller is not None else None,
            rollout_self=rollout_self,
            tie_break=tie_break,
        )
        self.actor = actor
        self.in_keys = ["state", "seat"] + [k for k in (actor.in_keys if actor is not None else []) if k != "state"]
        extra = [k for k in (actor.out_keys if actor is not None else []) if k not in OUT_KEYS]
        self.out_keys = list(OUT_KEYS) + (["actor_action"] if actor is not None else []) + extra

    @torch.no_grad()
    def forward(self, td: TensorDictBase) -> TensorDictBase:
        for key in ("state", "seat"):
            if key not in td.keys():
                raise ValueError(f"UCTDemonstrator: the TensorDict has no {key!r} key")
        if self.actor is not None:
            td = self.actor(td)
            if "action" in td.keys():
                td.set("actor_action", td.get("action").clone())
        state = td.get("state")
        seat = td.get("seat")
        unbatched = state.ndim == 1
        states = np.ascontiguousarray(state.reshape(-1, state.shape[-1]).cpu().numpy())
        seats = np.ascontiguousarray(seat.reshape(-1).cpu().numpy().astype(np.int64))
        n = states.shape[0]
        danger = None
        if self.trigger == "danger" or self.controller is not None:
            danger = np.zeros(n, dtype=np.bool_)
            is_danger_batch(states, seats, danger)
        planner = danger if self.trigger == "danger" else np.ones(n, dtype=np.bool_)
        budgets = None
        if self.controller is not None:
            budgets = self.controller.budgets(danger[planner])
        rollouts = np.zeros(n, dtype=np.int64)
        if self.planner == "safe_random":
            actions, visits, values = self._safe_random(states, seats, planner)
        elif planner.all():
            actions, visits, values = self.search.search(states, seats, budgets=budgets)
            rollouts[:] = self.search.rollouts if budgets is None else budgets
        else:
            actions = np.zeros(n, dtype=np.int64)
            visits = np.zeros((n, NUM_ACTIONS), dtype=np.float32)
            values = np.zeros((n, NUM_ACTIONS), dtype=np.float32)
            idx = np.flatnonzero(planner)
            if idx.size:  # game b keeps drawing from stream b
                streams = self.search.streams(n)
                sub = streams[idx]
                out = self.search.search(states[idx], seats[idx], rngs=sub, budgets=budgets)
                streams[idx] = sub
                actions[idx], visits[idx], values[idx] = out.action, out.visits, out.values
                rollouts[idx] = self.search.rollouts if budgets is None else budgets
        shape = state.shape[:-1] if not unbatched else ()
        device = state.device
        a = torch.from_numpy(actions).to(device).reshape(shape)
        step = torch.from_numpy(planner).to(device).reshape(shape)
        if self.trigger == "danger":
            a = torch.where(step, a, td.get("actor_action").reshape(shape))
        td.set("expert_action", a.clone())
        td.set("action", td.get("actor_action").reshape(shape).clone() if self.acting == "learner" else a)
        td.set("mcts_visits", torch.from_numpy(visits).to(device).reshape(*shape, NUM_ACTIONS))
        td.set("mcts_values", torch.from_numpy(values).to(device).reshape(*shape, NUM_ACTIONS))
        td.set("planner_step", step)
        td.set("mcts_rollouts", torch.from_numpy(rollouts).to(device).reshape(shape))
        return td

    def _safe_random(self, states: np.ndarray, seats: np.ndarray, planner: np.ndarray):
        """The ``planner="safe_random"`` move of every game: a uniform draw among its safe actions (rows outside
        ``planner`` get zero visits; their action is replaced by the actor's)."""
        n = states.shape[0]
        mask = np.zeros((n, NUM_ACTIONS), dtype=np.bool_)
        safe_action_mask_batch(states, seats, self._safe_mem, mask)
        draws = np.where(mask, self._safe_rng.random((n, NUM_ACTIONS)), -1.0)
        actions = draws.argmax(axis=1).astype(np.int64)
        visits = (mask / mask.sum(axis=1, keepdims=True)).astype(np.float32) * planner[:, None]
        return actions, visits, np.zeros((n, NUM_ACTIONS), dtype=np.float32)

    def window_keys(self) -> tuple[list[str], list[str]]:
        """The root and ``next`` keys a worker's window must keep for :meth:`window_logs`."""
        root = ["planner_step", "mcts_rollouts"]
        if self.learner is None:
            return root, []
        return root + ["state", "seat"], ["opponent_action"]

    def window_logs(self, batch: TensorDictBase) -> dict[str, float]:
        """After a worker's window (``[B, T]``): the planner's share of steps (``planner_share``), the mean and 90th
        percentile of the rollouts per planner move (``rollouts_mean``, ``rollouts_p90``) and, with the learned
        opponent model, its accuracy on this window before it learns from it (``opp_model_acc``; then a few Adam
        steps, and the search's weights are updated in place)."""
        logs: dict[str, float] = {}
        planner = batch.get("planner_step").reshape(-1)
        logs["planner_share"] = float(planner.float().mean())
        r = batch.get("mcts_rollouts").reshape(-1)[planner].double()
        if r.numel():
            logs["rollouts_mean"] = float(r.mean())
            logs["rollouts_p90"] = float(torch.quantile(r, 0.9))
        if self.learner is not None:
            states = batch.get("state").reshape(-1, batch.get("state").shape[-1]).cpu().numpy()
            seats = 1 - batch.get("seat").reshape(-1).cpu().numpy().astype(np.int64)
            acts = batch.get(("next", "opponent_action")).reshape(-1).cpu().numpy()
            logs["opp_model_acc"] = self.learner.update(states, seats, acts)
        return logs


def _numpy_policy(policy: Callable | None) -> Callable | None:
    """Wrap a rollout policy so that torch outputs come back as numpy."""
    if policy is None:
        return None
    if not callable(policy):
        raise ValueError(f"rollout_policy: expected a callable, got {type(policy).__name__}")

    def wrapped(states: np.ndarray, seats: np.ndarray) -> np.ndarray:
        p = policy(states, seats)
        if isinstance(p, torch.Tensor):
            p = p.detach().cpu().numpy()
        return np.asarray(p, dtype=np.float64)

    return wrapped


def exact_trackers(states: np.ndarray, seats: np.ndarray) -> np.ndarray:
    """Feature trackers that know the enemy's true ammo, blast strength and kick (the planner sees the full
    state, and a leaf state deep in the search has no observation history to track them from)."""
    from ..features.planes import T_AMMO, T_BLAST, T_EXTRA_BOMBS, T_KICK, TRACKER_SIZE

    out = np.zeros((states.shape[0], TRACKER_SIZE), dtype=np.int16)
    eo = OFF_AGENTS + (1 - seats.astype(np.int64)) * AGENT_FIELDS
    rows = np.arange(states.shape[0])
    out[:, T_AMMO] = states[rows, eo + A_AMMO]
    out[:, T_BLAST] = states[rows, eo + A_BLAST]
    out[:, T_KICK] = states[rows, eo + A_KICK]
    out[:, T_EXTRA_BOMBS] = 0
    return out


def make_network_rollout_policy(
    module: TensorDictModuleBase,
    obs_key: str = "observation",
    logits_key: str = "logits",
    mask_key: str | None = "action_mask",
    temperature: float = 1.0,
    danger_planes: int = 0,
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """A ``rollout_policy`` from a policy network: featurize the leaf states for their seat (28 planes,
    :func:`exact_trackers`, then ``danger_planes`` more for a ``model.danger_planes`` network,
    :func:`pomrl.features.danger.with_danger_planes`), run ``module`` (reads ``obs_key`` [+ ``mask_key``], writes
    ``logits_key``), and return ``softmax(logits / temperature)`` with illegal actions (the feature mask) at
    probability 0. A module that reads ``safe_mask`` (``model.action_filter: safe``) gets the leaf states' safe
    masks, and the actions outside them get probability 0 as well (:func:`pomrl.models.actor_critic.policy_mask`)."""
    from ..agents.memory import MEMORY_SIZE
    from ..agents.safe_random import safe_action_mask_batch
    from ..features import action_mask_batch, featurize_batch, new_planes
    from ..features.danger import with_danger_planes
    from ..models.actor_critic import policy_mask

    if not (isinstance(temperature, int | float) and math.isfinite(temperature) and temperature > 0):
        raise ValueError(f"temperature: expected a number > 0, got {temperature!r}")
    reads_safe = "safe_mask" in module.in_keys
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)

    @torch.no_grad()
    def policy(states: np.ndarray, seats: np.ndarray) -> np.ndarray:
        n = states.shape[0]
        planes = new_planes(n)
        featurize_batch(states, exact_trackers(states, seats), seats, planes)
        planes = with_danger_planes(planes, states, danger_planes)
        mask = np.zeros((n, NUM_ACTIONS), dtype=np.bool_)
        action_mask_batch(states, seats, mask)
        mask[~mask.any(axis=1)] = True
        data = {obs_key: torch.from_numpy(planes)}
        if mask_key is not None:
            data[mask_key] = torch.from_numpy(mask)
        allowed = torch.from_numpy(mask)
        if reads_safe:
            safe = np.zeros((n, NUM_ACTIONS), dtype=np.bool_)
            safe_action_mask_batch(states, seats.astype(np.int64), mem, safe)
            data["safe_mask"] = torch.from_numpy(safe)
            allowed = policy_mask(data["safe_mask"], allowed)
        td = module(TensorDict(data, batch_size=[n]))
        logits = td.get(logits_key).float() / temperature
        logits = logits.masked_fill(~allowed, float("-inf"))
        return torch.softmax(logits, dim=-1).numpy()

    return policy
