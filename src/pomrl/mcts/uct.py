"""Vanilla UCT (UCB1) on the Mini-Pommerman simulator, compiled with numba.

The search sees only the simulator: :func:`pomrl.sim.core.step_ws`, :func:`~pomrl.sim.core.copy_state`,
:func:`~pomrl.sim.core.is_done`, :func:`~pomrl.sim.core.reward` and flat ``int16`` states. It knows nothing of torch.

Algorithm (one *iteration* = one rollout; the budget is the number of iterations per move):

1. **Selection.** Start from a copy of the root state at the root node. While the current node has all 6
   actions expanded, pick the child maximising UCB1 ``Q/n + C * sqrt(ln N / n)`` (``N`` the parent's visits,
   ``n`` and ``Q`` the child's visits and value sum; ties go to the lowest action index), step the state with
   that action for the searcher and a **uniformly random action for the opponent**.
2. **Expansion.** At the first node with untried actions, pick one untried action uniformly at random, add its
   child node, and step (again with a random opponent action).
3. **Rollout.** From there both players act uniformly at random (the paper: "we simulate all agents as random
   agents") until the game ends or the depth limit is reached. The depth is counted from the root: a rollout
   never goes deeper than ``depth`` steps below the root state, tree steps included.
4. **Backpropagation.** The value is the terminal reward from the searcher's point of view (the simulator's
   ``reward(s, seat, tie_mode)``: +1 win, -1 loss, ties -1 in ``paper`` mode, a double death 0 in ``reference``
   mode), or 0 when the depth limit is reached before the game ends. It is added to every node on the path
   (values are always from the searcher's view: the opponent is treated as part of the environment, not as a
   minimising player, since it is modelled as random).

The move is the **robust child**: the root action with the most visits; ties go to the higher mean value, then
to the lower action index.

Open loop, not closed loop. A node is a *sequence of the searcher's actions* from the root, not a stored
state. Every iteration re-simulates the state from the root along the path, drawing fresh random opponent
actions. Why: the opponent is stochastic (random in the model), so one searcher action sequence leads to many
different states; a closed-loop tree would have to either branch on the opponent's 6 actions too (36 children
per node, which at 75-150 rollouts leaves almost every node with one visit and the tree two plies deep) or
freeze the first sampled opponent reply (which turns one random draw into a certainty: the search would trust
an opponent that once happened to stand still). Open loop averages over opponent replies in the node statistics,
which is the quantity a searcher facing a random opponent wants, and it needs no state storage: re-simulating
a path costs at most ``depth`` steps, which the rollout pays anyway. The price is that a node's value mixes
states, so deep nodes are noisier; with a 25-step horizon and the paper's budgets this is the better trade.

Memory is preallocated in a :class:`SearchWorkspace` (node arrays sized ``budget + 1``, since an iteration
adds at most one node; working states; simulator workspaces); nothing is allocated per iteration. The same
workspace serves a batch of ``B`` searches (one per game), each with its own random stream.

Network-biased rollouts (the paper's PI-A3C-NN): see :func:`descend_batch` / :func:`finish_batch` and
``docs/mcts.md``. The search is split at the expanded leaf: a compiled pass walks every game of the batch to
its leaf, Python evaluates the caller's ``rollout_policy(states, seats) -> probs [n, 6]`` once on all leaf states
(one batched call per iteration), and a compiled pass runs the rollouts, in which the **searcher's** actions are
drawn from the leaf's probabilities (the opponent stays uniform), then backpropagates.

Research options (``docs/mcts.md``; the defaults leave every draw as it was): a per-game budget (``budgets [B]``,
``demo.budget: adaptive``), a root filter (``allowed [B, 6]``: only safe actions at the root, ``action_filter:
safe``), a learned opponent model (kind LEARNED: a small network, :mod:`pomrl.mcts.opponent_model`, whose flat
weights the search reads) and safe rollouts (``self_kind`` SAFE_RANDOM: the searcher's own rollout moves are
safe_random's, a uniform draw among the actions the known bombs and flames do not make fatal, instead of uniform).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..agents.memory import MEM_PERSISTENT, MEMORY_SIZE
from ..agents.policy import OPPONENTS, RANDOM, SAFE_RANDOM, STATIC
from ..agents.policy import act as agent_act
from ..agents.safe_random import safe_action_mask_batch
from ..sim.constants import A_ALIVE, AGENT_FIELDS, NUM_ACTIONS, OFF_AGENTS, STATE_SIZE, TIE_MODES
from ..sim.core import WORKSPACE_SIZE, copy_state, is_done, reward, step_ws
from ..sim.rng import make_rngs, randint, uniform
from .opponent_model import MAX_ACTIVE, learned_act, num_weights

DEFAULT_DEPTH = 25
DEFAULT_C = math.sqrt(2.0)

# status of a descent
LEAF, TERMINAL, DEPTH_LIMIT, SKIPPED = 0, 1, 2, 3

LEARNED = 4  # the learned opponent model (pomrl.mcts.opponent_model), next to the agent kinds of pomrl.agents
#: the opponent models of the search: the built-in agents and ``learned``
OPPONENT_MODELS = {**OPPONENTS, "learned": LEARNED}
ACTION_FILTERS = ("none", "safe")
#: how the searcher itself moves in its rollouts (``UCTSearch(rollout_self=...)``): uniform (the paper) or
#: safe_random's draw
ROLLOUT_SELF = {"random": RANDOM, "safe_random": SAFE_RANDOM}
#: how the robust child breaks a tie (the same mean value, visits within one of the most): the first action (every
#: earlier search) or a uniform draw among the tied ones
TIE_BREAKS = ("first", "random")


class SearchOutput(NamedTuple):
    """The result of :meth:`UCTSearch.search` (and of :func:`uct_search`, for one game), like mctx's
    ``PolicyOutput``; it unpacks like the plain ``(action, visits, values)`` tuple it replaces.

    ``action``: the robust child of each game (int64 ``[B]``; an ``int`` from :func:`uct_search`); ``visits``:
    the root visit counts per action (float32 ``[B, 6]``, each row sums to the game's budget); ``values``: the
    mean backed-up value of each root action (float32 ``[B, 6]``, 0 for an action never tried).
    """

    action: np.ndarray | int
    visits: np.ndarray
    values: np.ndarray


class SearchWorkspace:
    """Preallocated memory for ``batch`` simultaneous searches of up to ``budget`` iterations each.

    Arrays (leading axis = game of the batch): ``children [B, budget+1, 6]`` (child node index or -1),
    ``n_children [B, budget+1]``, ``visits [B, budget+1]``, ``value_sum [B, budget+1]``, ``n_nodes [B]``,
    ``path [B, depth+1]`` (node indices of the current iteration), ``path_len [B]``, ``status [B]`` and
    ``leaf_value [B]`` (the result of the last descent), ``leaf_depth [B]``, ``states [B, S]`` (working
    states), ``sim_ws [B, W]`` (simulator scratch), ``opp_mem [B, M]`` (the opponent model's agent memory),
    ``opp_idx [B, A]`` / ``opp_val [B, A]`` (the learned opponent model's feature scratch), ``allowed
    [B, 6]`` (the root actions the search may take; all true unless the safe filter is on), ``budgets [B]`` (the
    iterations of each game's search; ``budget`` is their maximum).
    """

    def __init__(self, batch: int, budget: int, depth: int):
        if batch < 1 or budget < 1 or depth < 1:
            raise ValueError(f"workspace: batch, budget and depth must be >= 1, got {batch}, {budget}, {depth}")
        self.batch, self.budget, self.depth = int(batch), int(budget), int(depth)
        cap = self.budget + 1
        self.children = np.full((batch, cap, NUM_ACTIONS), -1, dtype=np.int32)
        self.n_children = np.zeros((batch, cap), dtype=np.int8)
        self.visits = np.zeros((batch, cap), dtype=np.int32)
        self.value_sum = np.zeros((batch, cap), dtype=np.float64)
        self.n_nodes = np.zeros(batch, dtype=np.int32)
        self.path = np.zeros((batch, self.depth + 1), dtype=np.int32)
        self.path_len = np.zeros(batch, dtype=np.int32)
        self.status = np.zeros(batch, dtype=np.int8)
        self.leaf_value = np.zeros(batch, dtype=np.float64)
        self.leaf_depth = np.zeros(batch, dtype=np.int32)
        self.states = np.zeros((batch, STATE_SIZE), dtype=np.int16)
        self.sim_ws = np.zeros((batch, WORKSPACE_SIZE), dtype=np.int32)
        self.opp_mem = np.zeros((batch, MEMORY_SIZE), dtype=np.int16)
        self.opp_idx = np.zeros((batch, MAX_ACTIVE), dtype=np.int64)
        self.opp_val = np.zeros((batch, MAX_ACTIVE), dtype=np.float32)
        self.allowed = np.ones((batch, NUM_ACTIONS), dtype=np.bool_)
        self.budgets = np.zeros(batch, dtype=np.int64)

    def fits(self, batch: int, budget: int, depth: int) -> bool:
        """Whether this workspace can hold ``batch`` searches of ``budget`` iterations to ``depth``."""
        return batch <= self.batch and budget <= self.budget and depth <= self.depth


# ---------------------------------------------------------------------------------------------------------
# compiled core (one game; the batch drivers loop over games). The kernels keep flat array parameters (bundling
# them into named tuples made the hot loops slower, docs/benchmarks.md); instead every call of a kernel with many
# arguments names them by keyword: numba folds keywords to positions when it compiles the caller, so it costs
# nothing inside compiled code, and two swapped arrays read as a wrong name at the call site.


@njit(cache=True, inline="always")
def _opp_action(st, seat, opp_kind, opp_mem, rng, opp_net, opp_idx, opp_val):
    """The modelled opponent's action: ``randint(rng, 6)`` for the random model (the paper), a draw from the
    learned model (weights ``opp_net``, scratch ``opp_idx`` / ``opp_val``) for LEARNED, else the agent's."""
    if opp_kind == RANDOM:
        return randint(rng, NUM_ACTIONS)
    if st[OFF_AGENTS + (1 - seat) * AGENT_FIELDS + A_ALIVE] == 0:
        return 0
    if opp_kind == LEARNED:
        return learned_act(s=st, seat=1 - seat, w=opp_net, idx=opp_idx, val=opp_val, rng=rng)
    return agent_act(opp_kind, st, 1 - seat, opp_mem, rng)


@njit(cache=True, inline="always")
def _step_pair(st, seat, a_me, a_op, sim_ws):
    if seat == 0:
        step_ws(st, a_me, a_op, sim_ws)
    else:
        step_ws(st, a_op, a_me, sim_ws)


@njit(cache=True)
def _reset_tree(children, n_children, visits, value_sum):
    for a in range(NUM_ACTIONS):
        children[0, a] = -1
    n_children[0] = 0
    visits[0] = 0
    value_sum[0] = 0.0


@njit(cache=True)
def _descend(
    root,
    seat,
    depth,
    c,
    tie_mode,
    rng,
    st,
    sim_ws,
    children,
    n_children,
    visits,
    value_sum,
    n_nodes,
    path,
    opp_kind,
    opp_mem,
    opp_net,
    opp_idx,
    opp_val,
    allowed,
    n_allowed,
):
    """Selection + expansion of one iteration. Returns (new n_nodes, path length, status, value, leaf depth).

    On return ``st`` holds the state reached; ``status`` is LEAF (rollout needed), TERMINAL (``value`` is the
    terminal reward) or DEPTH_LIMIT (value 0). At the root only the ``n_allowed`` actions with ``allowed[a]``
    are expanded and selected (all 6 unless the safe filter is on); below the root all 6.
    """
    copy_state(st, root)
    for i in range(MEM_PERSISTENT):  # a stateful opponent model starts each simulation with a blank memory
        opp_mem[i] = 0
    node = 0
    path[0] = 0
    plen = 1
    d = 0
    while True:
        if d >= depth:
            return n_nodes, plen, DEPTH_LIMIT, 0.0, d
        nc = n_children[node]
        lim = n_allowed if node == 0 else NUM_ACTIONS
        if nc < lim:
            # expansion: the k-th untried (allowed) action, k uniform
            k = randint(rng, lim - nc)
            a = 0
            for x in range(NUM_ACTIONS):
                if children[node, x] < 0 and (node != 0 or allowed[x]):
                    if k == 0:
                        a = x
                        break
                    k -= 1
            new = n_nodes
            n_nodes += 1
            for y in range(NUM_ACTIONS):
                children[new, y] = -1
            n_children[new] = 0
            visits[new] = 0
            value_sum[new] = 0.0
            children[node, a] = new
            n_children[node] = nc + 1
            a_op = _opp_action(
                st=st,
                seat=seat,
                opp_kind=opp_kind,
                opp_mem=opp_mem,
                rng=rng,
                opp_net=opp_net,
                opp_idx=opp_idx,
                opp_val=opp_val,
            )
            _step_pair(st=st, seat=seat, a_me=a, a_op=a_op, sim_ws=sim_ws)
            path[plen] = new
            plen += 1
            d += 1
            if is_done(st):
                return n_nodes, plen, TERMINAL, float(reward(st, seat, tie_mode)), d
            return n_nodes, plen, LEAF, 0.0, d
        # selection by UCB1 (all children visited at least once here; a filtered root action has none)
        log_n = math.log(visits[node])
        best_a = 0
        best_u = -1e300
        for x in range(NUM_ACTIONS):
            ch = children[node, x]
            if ch < 0:
                continue
            n = visits[ch]
            u = value_sum[ch] / n + c * math.sqrt(log_n / n)
            if u > best_u:
                best_u = u
                best_a = x
        node = children[node, best_a]
        a_op = _opp_action(
            st=st,
            seat=seat,
            opp_kind=opp_kind,
            opp_mem=opp_mem,
            rng=rng,
            opp_net=opp_net,
            opp_idx=opp_idx,
            opp_val=opp_val,
        )
        _step_pair(st=st, seat=seat, a_me=best_a, a_op=a_op, sim_ws=sim_ws)
        path[plen] = node
        plen += 1
        d += 1
        if is_done(st):
            return n_nodes, plen, TERMINAL, float(reward(st, seat, tie_mode)), d


@njit(cache=True)
def _sample(probs, rng):
    u = uniform(rng)
    acc = 0.0
    for a in range(NUM_ACTIONS - 1):
        acc += probs[a]
        if u < acc:
            return a
    return NUM_ACTIONS - 1


# The two rollout loops of the common opponent models, each without the opponent model's dispatch: the same draws
# in the same order as :func:`_rollout`'s general loop, which numba compiles to a slower loop even when the branch
# taken is the cheap one (any branch inside these loops costs about as much; docs/benchmarks.md, "The rollout
# loops without the opponent model's dispatch").


@njit(cache=True)
def _random_rollout(st, seat, d, depth, tie_mode, rng, sim_ws):
    """:func:`_rollout` with both players uniform (the paper): the searcher's draw, then the opponent's."""
    while d < depth:
        a_me = randint(rng, NUM_ACTIONS)
        a_op = randint(rng, NUM_ACTIONS)
        _step_pair(st=st, seat=seat, a_me=a_me, a_op=a_op, sim_ws=sim_ws)
        d += 1
        if is_done(st):
            return float(reward(st, seat, tie_mode))
    return 0.0


@njit(cache=True)
def _static_rollout(st, seat, d, depth, tie_mode, rng, sim_ws):
    """:func:`_rollout` with a uniform searcher and the static opponent (it always stops, alive or not)."""
    while d < depth:
        a_me = randint(rng, NUM_ACTIONS)
        _step_pair(st=st, seat=seat, a_me=a_me, a_op=0, sim_ws=sim_ws)
        d += 1
        if is_done(st):
            return float(reward(st, seat, tie_mode))
    return 0.0


@njit(cache=True)
def _rollout(
    st, seat, d, depth, tie_mode, rng, sim_ws, probs, use_probs, self_kind, opp_kind, opp_mem, opp_net, opp_idx, opp_val
):
    """Play both sides from ``st`` (at depth ``d`` below the root) to a terminal state or ``depth``: the searcher
    draws from ``probs`` (``use_probs``), else uniformly (``self_kind`` RANDOM) or as safe_random (SAFE_RANDOM,
    with ``opp_mem``'s scratch part, which no model keeps between calls); the opponent as ``opp_kind``."""
    plain = self_kind == RANDOM and not use_probs
    if plain and opp_kind == RANDOM:
        return _random_rollout(st=st, seat=seat, d=d, depth=depth, tie_mode=tie_mode, rng=rng, sim_ws=sim_ws)
    if plain and opp_kind == STATIC:
        return _static_rollout(st=st, seat=seat, d=d, depth=depth, tie_mode=tie_mode, rng=rng, sim_ws=sim_ws)
    while d < depth:
        if use_probs:
            a_me = _sample(probs, rng)
        elif self_kind == RANDOM:
            a_me = randint(rng, NUM_ACTIONS)
        else:
            a_me = agent_act(self_kind, st, seat, opp_mem, rng)
        a_op = _opp_action(
            st=st,
            seat=seat,
            opp_kind=opp_kind,
            opp_mem=opp_mem,
            rng=rng,
            opp_net=opp_net,
            opp_idx=opp_idx,
            opp_val=opp_val,
        )
        _step_pair(st=st, seat=seat, a_me=a_me, a_op=a_op, sim_ws=sim_ws)
        d += 1
        if is_done(st):
            return float(reward(st, seat, tie_mode))
    return 0.0


@njit(cache=True, inline="always")
def _backprop(path, plen, visits, value_sum, v):
    for i in range(plen):
        nd = path[i]
        visits[nd] += 1
        value_sum[nd] += v


@njit(cache=True)
def _root_stats(children, visits, value_sum, out_visits, out_values):
    """Root visit counts and mean values per action; returns the robust child."""
    best = 0
    best_n = -1
    best_q = -1e300
    for a in range(NUM_ACTIONS):
        ch = children[0, a]
        n = 0
        q = 0.0
        if ch >= 0:
            n = visits[ch]
            if n > 0:
                q = value_sum[ch] / n
        out_visits[a] = n
        out_values[a] = q
        if n > best_n or (n == best_n and q > best_q):
            best = a
            best_n = n
            best_q = q
    return best


@njit(cache=True)
def _count(allowed):
    n = 0
    for a in range(NUM_ACTIONS):
        if allowed[a]:
            n += 1
    return n


@njit(cache=True, nogil=True)  # nogil: searchers of their own in threads run in parallel (pomrl.distill)
def search_batch(
    roots,
    seats,
    budgets,
    depth,
    c,
    tie_mode,
    rngs,
    states,
    sim_ws,
    children,
    n_children,
    visits,
    value_sum,
    path,
    opp_kind,
    roll_kind,
    self_kind,
    opp_mem,
    opp_net,
    opp_idx,
    opp_val,
    allowed,
    out_actions,
    out_visits,
    out_values,
):
    """Vanilla UCT with uniform random rollouts for every game ``b`` of ``roots [B, S]``.

    ``seats [B]`` the searching player, ``budgets [B]`` the iterations of each game's search, ``rngs [B, 1]``
    the per-game streams, ``opp_kind`` / ``roll_kind`` the opponent model in the tree / in the rollouts (agent
    kinds of :mod:`pomrl.agents` or LEARNED; RANDOM for the paper), ``self_kind`` the searcher's own rollout moves
    (RANDOM, the paper, or SAFE_RANDOM; :data:`ROLLOUT_SELF`), ``opp_net`` the learned model's flat weights
    (any float32 array when unused), ``allowed [B, 6]`` the root actions each search may take, the other arrays
    from a :class:`SearchWorkspace`; writes ``out_actions [B]``, ``out_visits [B, 6]``, ``out_values [B, 6]``.
    """
    dummy = np.zeros(NUM_ACTIONS, dtype=np.float64)
    for b in range(roots.shape[0]):
        ch = children[b]
        nch = n_children[b]
        vis = visits[b]
        vs = value_sum[b]
        pth = path[b]
        rng = rngs[b]
        st = states[b]
        sws = sim_ws[b]
        seat = seats[b]
        om = opp_mem[b]
        oix = opp_idx[b]
        ova = opp_val[b]
        alw = allowed[b]
        n_alw = _count(alw)
        _reset_tree(children=ch, n_children=nch, visits=vis, value_sum=vs)
        n_nodes = 1
        for _ in range(budgets[b]):
            n_nodes, plen, status, v, d = _descend(
                root=roots[b],
                seat=seat,
                depth=depth,
                c=c,
                tie_mode=tie_mode,
                rng=rng,
                st=st,
                sim_ws=sws,
                children=ch,
                n_children=nch,
                visits=vis,
                value_sum=vs,
                n_nodes=n_nodes,
                path=pth,
                opp_kind=opp_kind,
                opp_mem=om,
                opp_net=opp_net,
                opp_idx=oix,
                opp_val=ova,
                allowed=alw,
                n_allowed=n_alw,
            )
            if status == LEAF:
                v = _rollout(
                    st=st,
                    seat=seat,
                    d=d,
                    depth=depth,
                    tie_mode=tie_mode,
                    rng=rng,
                    sim_ws=sws,
                    probs=dummy,
                    use_probs=False,
                    self_kind=self_kind,
                    opp_kind=roll_kind,
                    opp_mem=om,
                    opp_net=opp_net,
                    opp_idx=oix,
                    opp_val=ova,
                )
            _backprop(path=pth, plen=plen, visits=vis, value_sum=vs, v=v)
        out_actions[b] = _root_stats(
            children=ch, visits=vis, value_sum=vs, out_visits=out_visits[b], out_values=out_values[b]
        )


@njit(cache=True)
def reset_batch_trees(children, n_children, visits, value_sum, n_nodes, batch):
    """Start a new search in games 0..batch-1 (root node only)."""
    for b in range(batch):
        _reset_tree(children=children[b], n_children=n_children[b], visits=visits[b], value_sum=value_sum[b])
        n_nodes[b] = 1


@njit(cache=True)
def descend_batch(
    roots,
    seats,
    depth,
    c,
    tie_mode,
    rngs,
    states,
    sim_ws,
    children,
    n_children,
    visits,
    value_sum,
    n_nodes,
    path,
    path_len,
    status,
    leaf_value,
    leaf_depth,
    opp_kind,
    opp_mem,
    opp_net,
    opp_idx,
    opp_val,
    allowed,
    budgets,
    iteration,
):
    """Selection + expansion of iteration ``iteration`` in every game whose budget is larger (the others get
    status SKIPPED); leaves the reached states in ``states``."""
    for b in range(roots.shape[0]):
        if iteration >= budgets[b]:
            status[b] = SKIPPED
            continue
        nn, plen, stt, v, d = _descend(
            root=roots[b],
            seat=seats[b],
            depth=depth,
            c=c,
            tie_mode=tie_mode,
            rng=rngs[b],
            st=states[b],
            sim_ws=sim_ws[b],
            children=children[b],
            n_children=n_children[b],
            visits=visits[b],
            value_sum=value_sum[b],
            n_nodes=n_nodes[b],
            path=path[b],
            opp_kind=opp_kind,
            opp_mem=opp_mem[b],
            opp_net=opp_net,
            opp_idx=opp_idx[b],
            opp_val=opp_val[b],
            allowed=allowed[b],
            n_allowed=_count(allowed[b]),
        )
        n_nodes[b] = nn
        path_len[b] = plen
        status[b] = stt
        leaf_value[b] = v
        leaf_depth[b] = d


@njit(cache=True)
def finish_batch(
    seats,
    depth,
    tie_mode,
    rngs,
    states,
    sim_ws,
    visits,
    value_sum,
    path,
    path_len,
    status,
    leaf_value,
    leaf_depth,
    probs,
    opp_kind,
    opp_mem,
    opp_net,
    opp_idx,
    opp_val,
):
    """Rollouts (searcher's actions drawn from ``probs [B, 6]``, the opponent model's) and backpropagation
    (games with status SKIPPED are left alone)."""
    for b in range(seats.shape[0]):
        if status[b] == SKIPPED:
            continue
        v = leaf_value[b]
        if status[b] == LEAF:
            v = _rollout(
                st=states[b],
                seat=seats[b],
                d=leaf_depth[b],
                depth=depth,
                tie_mode=tie_mode,
                rng=rngs[b],
                sim_ws=sim_ws[b],
                probs=probs[b],
                use_probs=True,
                self_kind=RANDOM,
                opp_kind=opp_kind,
                opp_mem=opp_mem[b],
                opp_net=opp_net,
                opp_idx=opp_idx[b],
                opp_val=opp_val[b],
            )
        _backprop(path=path[b], plen=path_len[b], visits=visits[b], value_sum=value_sum[b], v=v)


@njit(cache=True)
def root_stats_batch(children, visits, value_sum, batch, out_actions, out_visits, out_values):
    """Robust child, root visits and mean values for games 0..batch-1."""
    for b in range(batch):
        out_actions[b] = _root_stats(
            children=children[b],
            visits=visits[b],
            value_sum=value_sum[b],
            out_visits=out_visits[b],
            out_values=out_values[b],
        )


# ---------------------------------------------------------------------------------------------------------
# Python side


def _tie_mode(tie_mode) -> int:
    if isinstance(tie_mode, str):
        if tie_mode not in TIE_MODES:
            raise ValueError(f"tie_mode: unknown tie mode {tie_mode!r}; expected one of {sorted(TIE_MODES)}")
        return TIE_MODES[tie_mode]
    if isinstance(tie_mode, bool) or int(tie_mode) not in TIE_MODES.values():
        raise ValueError(f"tie_mode: expected one of {sorted(TIE_MODES)} or their ids, got {tie_mode!r}")
    return int(tie_mode)


def check_params(rollouts, depth, c) -> tuple[int, int, float]:
    """Validate the search parameters (ValueError naming the bad one); returns them as (int, int, float)."""
    if isinstance(rollouts, bool) or int(rollouts) != rollouts or rollouts < 1:
        raise ValueError(f"rollouts: expected an integer >= 1, got {rollouts!r}")
    if isinstance(depth, bool) or int(depth) != depth or depth < 1:
        raise ValueError(f"depth: expected an integer >= 1, got {depth!r}")
    if not (isinstance(c, int | float) and math.isfinite(c) and c >= 0):
        raise ValueError(f"c: expected a finite number >= 0, got {c!r}")
    return int(rollouts), int(depth), float(c)


def _check_roots(states: np.ndarray, seats: np.ndarray) -> None:
    if states.ndim != 2 or states.shape[1] != STATE_SIZE or states.dtype != np.int16:
        raise ValueError(f"state: expected int16 [B, {STATE_SIZE}], got {states.dtype} {list(states.shape)}")
    if seats.shape != (states.shape[0],):
        raise ValueError(f"seat: expected shape [{states.shape[0]}], got {list(seats.shape)}")
    if np.any((seats != 0) & (seats != 1)):
        raise ValueError(f"seat: every seat must be 0 or 1, got {sorted(set(seats.tolist()))}")
    for b in range(states.shape[0]):
        if is_done(states[b]):
            raise ValueError(f"state[{b}]: the game is already over; there is no move to search")


class UCTSearch:
    """A reusable UCT searcher: fixed parameters, one workspace, one random stream per batch slot.

    ``search(states [B, S] int16, seats [B]) -> SearchOutput(action int64 [B], visits float32 [B, 6], values float32
    [B, 6])`` (a named tuple; it unpacks like ``actions, visits, values = ...``).
    ``visits`` are the root visit counts (they sum to the game's budget, ``rollouts`` by default), ``values`` the
    mean backed-up value of each root action (0 for an action never tried, which only happens when the budget is
    below the number of root actions, or for an action the safe filter removed).

    ``rollout_policy``: optional callable ``(states [n, S] int16, seats [n] int64) -> probs [n, 6]`` (rows summing
    to 1); when given, the searcher's rollout actions are drawn from the probabilities of the expanded leaf state
    (evaluated once per iteration, batched over the games), see the module docstring.

    The streams are derived from ``seed`` (slot ``b`` of the batch owns stream ``b``) and advance from call to
    call, so a searcher built with the same seed and fed the same positions makes the same moves.

    ``opponent``: how the other player moves inside the search, in the tree and in the rollouts: ``random``
    (uniform over the 6 actions, the paper's "we simulate all agents as random agents"), another agent of
    :data:`pomrl.agents.OPPONENTS` (``static``, ``simple``, ``safe_random``; an ablation: the search then knows
    its opponent) or ``learned`` (a small network, :mod:`pomrl.mcts.opponent_model`, whose flat float32 weights
    ``opponent_weights`` the search reads at every call: updating that array in place updates the model). A
    stateful model (SimpleAgent) starts every simulation with a blank memory. ``rollout_opponent``: a different
    model for the rollouts only (None: the same as ``opponent``). ``rollout_self``: how the searcher itself moves in
    the rollouts, ``random`` (uniform, the paper) or ``safe_random`` (safe rollouts: a uniform draw among the
    actions :func:`pomrl.agents.safe_random.safe_action_mask` does not prove fatal, so a rollout after a bomb does
    not walk into its blast); ``rollout_policy``, when given, replaces it. ``tie_break``: the move when root actions
    tie with the robust child, ``first`` (the kernel's choice: most visits, then best mean value, then the lowest
    action, Stop first; every pinned search) or ``random`` (a uniform draw among the actions with the robust child's
    mean value and visits within one of its count, UCB's round-robin over equal values leaving counts that differ by
    one; from a numpy stream of its own seeded by ``seed``, so the search's own draws are unchanged). With safe
    rollouts the values are often flat, and ``first`` then labels nearly every quiet state Stop (docs/mcts.md
    "Safe rollouts").

    ``action_filter``: ``none`` (the paper) or ``safe``: the root expands and selects only the actions of
    :func:`pomrl.agents.safe_random.safe_action_mask` (never empty), so the move is always one of them; below the
    root the tree and the rollouts are unfiltered. ``max_rollouts``: the largest per-game budget
    ``search(..., budgets=...)`` will be given (sizes the workspace once; None: ``rollouts``).
    """

    def __init__(
        self,
        rollouts: int = 75,
        depth: int = DEFAULT_DEPTH,
        c: float = DEFAULT_C,
        tie_mode: str | int = "paper",
        seed: int = 0,
        rollout_policy=None,
        opponent: str = "random",
        rollout_opponent: str | None = None,
        action_filter: str = "none",
        opponent_weights: np.ndarray | None = None,
        max_rollouts: int | None = None,
        rollout_self: str = "random",
        tie_break: str = "first",
    ):
        self.rollouts, self.depth, self.c = check_params(rollouts, depth, c)
        if rollout_self not in ROLLOUT_SELF:
            raise ValueError(f"rollout_self: expected one of {list(ROLLOUT_SELF)}, got {rollout_self!r}")
        if tie_break not in TIE_BREAKS:
            raise ValueError(f"tie_break: expected one of {list(TIE_BREAKS)}, got {tie_break!r}")
        self.rollout_self, self.tie_break = rollout_self, tie_break
        self._tie_rng = np.random.default_rng([int(seed), 0x71E])
        self.max_rollouts = self.rollouts
        if max_rollouts is not None:
            self.max_rollouts = max(self.rollouts, check_params(max_rollouts, depth, c)[0])
        rollout_opponent = opponent if rollout_opponent is None else rollout_opponent
        for name, model in (("opponent", opponent), ("rollout_opponent", rollout_opponent)):
            if model not in OPPONENT_MODELS:
                raise ValueError(f"{name}: unknown opponent model {model!r}; expected one of {sorted(OPPONENT_MODELS)}")
        self.opponent, self.rollout_opponent = opponent, rollout_opponent
        self.opponent_kind = OPPONENT_MODELS[opponent]
        self.rollout_opponent_kind = OPPONENT_MODELS[rollout_opponent]
        self.opponent_weights = np.zeros(1, dtype=np.float32)
        if LEARNED in (self.opponent_kind, self.rollout_opponent_kind):
            self.opponent_weights = _check_weights(opponent_weights)
        if action_filter not in ACTION_FILTERS:
            raise ValueError(f"action_filter: expected one of {list(ACTION_FILTERS)}, got {action_filter!r}")
        self.action_filter = action_filter
        self._mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
        self.tie_mode = _tie_mode(tie_mode)
        if rollout_policy is not None and not callable(rollout_policy):
            raise ValueError(f"rollout_policy: expected a callable, got {type(rollout_policy).__name__}")
        self.rollout_policy = rollout_policy
        self.seed = int(seed)
        self.workspace: SearchWorkspace | None = None
        self.rngs = np.zeros((0, 1), dtype=np.uint64)

    def _prepare(self, batch: int, budget: int | None = None) -> SearchWorkspace:
        ws = self.workspace
        budget = self.max_rollouts if budget is None else max(budget, self.max_rollouts)
        if ws is None or not ws.fits(batch, budget, self.depth):
            size = max(batch, ws.batch if ws else 0)
            ws = self.workspace = SearchWorkspace(size, max(budget, ws.budget if ws else 0), self.depth)
        if self.rngs.shape[0] < batch:
            fresh = make_rngs(self.seed, batch)
            fresh[: self.rngs.shape[0]] = self.rngs  # keep the streams already in use
            self.rngs = fresh
        return ws

    def streams(self, batch: int) -> np.ndarray:
        """The searcher's own streams of slots ``0..batch-1`` (uint64 ``[batch, 1]``, a view; grown if needed)."""
        self._prepare(batch)
        return self.rngs[:batch]

    def search(
        self, states: np.ndarray, seats, rngs: np.ndarray | None = None, budgets: np.ndarray | None = None
    ) -> SearchOutput:
        """Search every game of the batch; see the class docstring. Returns a :class:`SearchOutput`
        ``(action [B], visits [B, 6], values [B, 6])``.

        ``rngs`` (optional, uint64 ``[B, 1]``): draw from these streams (advanced in place) instead of the
        searcher's own, e.g. one stream per game so that a game's moves do not depend on the games before it.
        ``budgets`` (optional, integers ``[B]`` >= 1): each game's number of iterations (default ``rollouts``).
        """
        states = np.ascontiguousarray(states)
        if states.ndim == 1:
            states = states[None]
        seats = np.ascontiguousarray(np.atleast_1d(np.asarray(seats)), dtype=np.int64)
        _check_roots(states, seats)
        batch = states.shape[0]
        top = None
        if budgets is not None:
            budgets = np.asarray(budgets)
            if budgets.shape != (batch,) or budgets.dtype.kind not in "iu" or (batch and budgets.min() < 1):
                raise ValueError(f"budgets: expected integers >= 1 of shape [{batch}], got {budgets!r}")
            top = int(budgets.max())
        ws = self._prepare(batch, top)
        if budgets is None:
            ws.budgets[:batch] = self.rollouts
        else:
            ws.budgets[:batch] = budgets
        if self.action_filter == "safe":
            safe_action_mask_batch(states, seats, self._mem, ws.allowed[:batch])
        actions = np.zeros(batch, dtype=np.int64)
        visits = np.zeros((batch, NUM_ACTIONS), dtype=np.float32)
        values = np.zeros((batch, NUM_ACTIONS), dtype=np.float32)
        if rngs is None:
            rngs = self.rngs[:batch]
        elif rngs.dtype != np.uint64 or rngs.shape != (batch, 1):
            raise ValueError(f"rngs: expected uint64 [{batch}, 1], got {rngs.dtype} {list(rngs.shape)}")
        if self.rollout_policy is None:
            search_batch(
                roots=states,
                seats=seats,
                budgets=ws.budgets,
                depth=self.depth,
                c=self.c,
                tie_mode=self.tie_mode,
                rngs=rngs,
                states=ws.states,
                sim_ws=ws.sim_ws,
                children=ws.children,
                n_children=ws.n_children,
                visits=ws.visits,
                value_sum=ws.value_sum,
                path=ws.path,
                opp_kind=self.opponent_kind,
                roll_kind=self.rollout_opponent_kind,
                self_kind=ROLLOUT_SELF[self.rollout_self],
                opp_mem=ws.opp_mem,
                opp_net=self.opponent_weights,
                opp_idx=ws.opp_idx,
                opp_val=ws.opp_val,
                allowed=ws.allowed,
                out_actions=actions,
                out_visits=visits,
                out_values=values,
            )
        else:
            self._search_biased(states, seats, ws, rngs, actions, visits, values)
        if self.tie_break == "random":
            self._break_ties(actions, visits, values)
        return SearchOutput(action=actions, visits=visits, values=values)

    def _break_ties(self, actions: np.ndarray, visits: np.ndarray, values: np.ndarray) -> None:
        """``tie_break="random"``: where other visited root actions have the robust child's mean value and visits
        within one of its count, replace the kernel's choice by a uniform draw among them and it; one draw per such
        game, in batch order."""
        rows = np.arange(actions.shape[0])
        tied = (visits >= visits[rows, actions][:, None] - 1) & (values == values[rows, actions][:, None])
        tied &= visits > 0  # never an action the root filter removed
        multi = np.flatnonzero(tied.sum(axis=1) > 1)
        if multi.size:
            draws = np.where(tied[multi], self._tie_rng.random((multi.size, NUM_ACTIONS)), -1.0)
            actions[multi] = draws.argmax(axis=1)

    def _search_biased(self, states, seats, ws, rngs, actions, visits, values) -> None:
        batch = states.shape[0]
        reset_batch_trees(
            children=ws.children,
            n_children=ws.n_children,
            visits=ws.visits,
            value_sum=ws.value_sum,
            n_nodes=ws.n_nodes,
            batch=batch,
        )
        probs = np.zeros((batch, NUM_ACTIONS), dtype=np.float64)
        for it in range(int(ws.budgets[:batch].max())):
            descend_batch(
                roots=states,
                seats=seats,
                depth=self.depth,
                c=self.c,
                tie_mode=self.tie_mode,
                rngs=rngs,
                states=ws.states,
                sim_ws=ws.sim_ws,
                children=ws.children,
                n_children=ws.n_children,
                visits=ws.visits,
                value_sum=ws.value_sum,
                n_nodes=ws.n_nodes,
                path=ws.path,
                path_len=ws.path_len,
                status=ws.status,
                leaf_value=ws.leaf_value,
                leaf_depth=ws.leaf_depth,
                opp_kind=self.opponent_kind,
                opp_mem=ws.opp_mem,
                opp_net=self.opponent_weights,
                opp_idx=ws.opp_idx,
                opp_val=ws.opp_val,
                allowed=ws.allowed,
                budgets=ws.budgets,
                iteration=it,
            )
            need = np.flatnonzero(ws.status[:batch] == LEAF)
            if need.size:
                p = np.asarray(self.rollout_policy(ws.states[need].copy(), seats[need].copy()), dtype=np.float64)
                if p.shape != (need.size, NUM_ACTIONS):
                    raise ValueError(f"rollout_policy: expected probabilities [{need.size}, 6], got {list(p.shape)}")
                if not np.all(np.isfinite(p)) or np.any(p < 0):
                    raise ValueError("rollout_policy: probabilities must be finite and >= 0")
                tot = p.sum(axis=1, keepdims=True)
                if np.any(tot <= 0):
                    raise ValueError("rollout_policy: every row of probabilities must have a positive sum")
                probs[need] = p / tot
            finish_batch(
                seats=seats,
                depth=self.depth,
                tie_mode=self.tie_mode,
                rngs=rngs,
                states=ws.states,
                sim_ws=ws.sim_ws,
                visits=ws.visits,
                value_sum=ws.value_sum,
                path=ws.path,
                path_len=ws.path_len,
                status=ws.status,
                leaf_value=ws.leaf_value,
                leaf_depth=ws.leaf_depth,
                probs=probs,
                opp_kind=self.rollout_opponent_kind,
                opp_mem=ws.opp_mem,
                opp_net=self.opponent_weights,
                opp_idx=ws.opp_idx,
                opp_val=ws.opp_val,
            )
        root_stats_batch(
            children=ws.children,
            visits=ws.visits,
            value_sum=ws.value_sum,
            batch=batch,
            out_actions=actions,
            out_visits=visits,
            out_values=values,
        )


def _check_weights(weights) -> np.ndarray:
    """The learned model's flat float32 weights (kept, not copied); ValueError unless a valid layout."""
    if not isinstance(weights, np.ndarray) or weights.dtype != np.float32 or weights.ndim != 1:
        raise ValueError("opponent_weights: the learned opponent model needs its flat float32 weights (1-D array)")
    hidden = (weights.shape[0] - NUM_ACTIONS) // (num_weights(1) - NUM_ACTIONS)
    if hidden < 1 or num_weights(hidden) != weights.shape[0] or not weights.flags.c_contiguous:
        raise ValueError(f"opponent_weights: {weights.shape[0]} values is not a contiguous layout of the model")
    return weights


def uct_search(
    state: np.ndarray,
    seat: int,
    rollouts: int = 75,
    depth: int = DEFAULT_DEPTH,
    c: float = DEFAULT_C,
    tie_mode: str | int = "paper",
    seed: int = 0,
    rollout_policy=None,
    opponent: str = "random",
    rollout_opponent: str | None = None,
    action_filter: str = "none",
    opponent_weights: np.ndarray | None = None,
    rollout_self: str = "random",
    tie_break: str = "first",
) -> SearchOutput:
    """One search from one state (a fresh searcher): a :class:`SearchOutput` ``(action int, visits [6], mean
    values [6])``."""
    s = UCTSearch(
        rollouts=rollouts,
        depth=depth,
        c=c,
        tie_mode=tie_mode,
        seed=seed,
        rollout_policy=rollout_policy,
        opponent=opponent,
        rollout_opponent=rollout_opponent,
        action_filter=action_filter,
        opponent_weights=opponent_weights,
        rollout_self=rollout_self,
        tie_break=tie_break,
    )
    out = s.search(np.asarray(state)[None], [seat])
    return SearchOutput(action=int(out.action[0]), visits=out.visits[0], values=out.values[0])
