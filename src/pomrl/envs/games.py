"""The compiled hot path shared by :class:`~pomrl.envs.MiniPommermanEnv` and the Gymnasium env: B games held as
numpy arrays, reset and stepped (learner action + opponent action + sim step + rewards + trackers + features)
by one ``@njit`` call each. No torch here.

Per-game randomness comes from three splitmix streams per game (:mod:`pomrl.sim.rng`), all derived from one seed
by :func:`make_games` / :func:`seed_games`: ``board_rngs`` (board generation), ``seat_rngs`` (the learner's seat
per episode) and ``opp_rngs`` (the opponent's own draws). Same seed, same games, same opponent moves.

The kernels take flat arrays; every call of one with many arguments names them by keyword (numba folds keywords to
positions: free inside compiled code, about 2 us per call from Python, +0.8 us for the :func:`view_outputs` dict that
gives the output arrays their kernel names; a B=1 ``step_games_nb`` call went from 5.7 to 8.5 us).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from numba import njit

from ..agents import MEMORY_SIZE, act, opponent_id, reset_memory
from ..agents.safe_random import safe_action_mask_batch
from ..features.planes import (
    NUM_PLANES,
    TRACKER_SIZE,
    action_mask,
    featurize_flat,
    reset_tracker,
    update_tracker,
)
from ..sim.constants import (
    A_ALIVE,
    AGENT_FIELDS,
    B_COL,
    B_OWNER,
    B_ROW,
    BOMB,
    BOMB_FIELDS,
    NCELLS,
    NUM_ACTIONS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_BOMBS,
    OFF_NBOMBS,
    PASSAGE,
    STATE_SIZE,
    N,
    start_mode_id,
    tie_mode_id,
)
from ..sim.core import is_done, new_workspace, reward, step_ws
from ..sim.generate import reset
from ..sim.rng import make_rngs, randint

SEAT_RANDOM = -1


def learner_seat_id(v) -> int:
    """``"random"`` -> -1 (drawn per episode), 0 or 1 -> that seat; ValueError otherwise."""
    if isinstance(v, str) and v == "random":
        return SEAT_RANDOM
    if isinstance(v, bool) or v not in (0, 1, "0", "1"):
        raise ValueError(f"learner_seat must be 'random', 0 or 1, got {v!r}")
    return int(v)


def make_games(
    num_envs: int,
    opponent: str = "static",
    start_mode: str = "random_corners",
    tie_mode: str = "paper",
    learner_seat="random",
    seed: int = 0,
    safe_mask: bool = False,
    opponent_action: bool = False,
) -> SimpleNamespace:
    """Allocate the arrays of ``num_envs`` games (not yet reset; call :func:`reset_games`). ``safe_mask`` /
    ``opponent_action``: also fill the outputs ``safe_mask`` (safe_random's safe actions of the learner,
    :func:`pomrl.agents.safe_random.safe_action_mask`) / ``opp_action`` (the opponent's action in the step)."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    B = int(num_envs)
    g = SimpleNamespace(
        num_envs=B,
        opp_kind=opponent_id(opponent),
        start_mode=start_mode_id(start_mode),
        tie_mode=tie_mode_id(tie_mode),
        learner_seat=learner_seat_id(learner_seat),
        states=np.zeros((B, STATE_SIZE), dtype=np.int16),
        scratch=np.zeros((2, STATE_SIZE), dtype=np.int16),
        seats=np.zeros(B, dtype=np.int64),
        opp_mems=np.zeros((B, MEMORY_SIZE), dtype=np.int16),
        trackers=np.zeros((B, TRACKER_SIZE), dtype=np.int16),
        ep_return=np.zeros(B, dtype=np.float32),
        ws=new_workspace(),
        want_safe_mask=bool(safe_mask),
        want_opp_action=bool(opponent_action),
        safe_mem=np.zeros(MEMORY_SIZE, dtype=np.int16),
    )
    seed_games(g, seed)
    return g


def seed_games(g: SimpleNamespace, seed: int) -> None:
    """Derive every random stream of ``g`` from ``seed`` (takes effect at the next reset of each game)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    st = make_rngs(int(seed) % (2**63), 3 * g.num_envs)
    g.board_rngs = st[: g.num_envs].copy()
    g.seat_rngs = st[g.num_envs : 2 * g.num_envs].copy()
    g.opp_rngs = st[2 * g.num_envs :].copy()


def new_outputs(B: int) -> SimpleNamespace:
    """Fresh output arrays for one reset or step of ``B`` games (fresh, so tensors may share their memory)."""
    return SimpleNamespace(
        obs=np.empty((B, NUM_PLANES, N, N), dtype=np.float32),
        state=np.empty((B, STATE_SIZE), dtype=np.int16),
        seat=np.empty(B, dtype=np.int64),
        mask=np.empty((B, NUM_ACTIONS), dtype=np.bool_),
        reward=np.empty((B, 1), dtype=np.float32),
        done=np.empty((B, 1), dtype=np.bool_),
        ep_reward=np.empty((B, 1), dtype=np.float32),
        outcome=np.empty((B, 1), dtype=np.int64),
        suicide=np.empty((B, 1), dtype=np.bool_),
        kill=np.empty((B, 1), dtype=np.bool_),
        safe_mask=np.empty((B, NUM_ACTIONS), dtype=np.bool_),
        opp_action=np.zeros(B, dtype=np.int64),
    )


@njit(cache=True)
def _write_view(b, states, seats, trackers, obs, state_out, seat_out, mask_out):
    s = states[b]
    seat = seats[b]
    featurize_flat(s, trackers[b], seat, obs[b].reshape(NUM_PLANES * NCELLS))
    action_mask(s, seat, mask_out[b])
    for i in range(STATE_SIZE):
        state_out[b, i] = s[i]
    seat_out[b] = seat


@njit(cache=True)
def _reset_row(
    b,
    regenerate,
    start_mode,
    learner_seat,
    states,
    seats,
    board_rngs,
    seat_rngs,
    opp_mems,
    trackers,
    ep_return,
    obs,
    state_out,
    seat_out,
    mask_out,
    reward_out,
    done_out,
    ep_reward_out,
    outcome_out,
    suicide_out,
    kill_out,
):
    """Game ``b`` of a reset: regenerate it if ``regenerate`` (board, seat, opponent memory, tracker, return),
    then write its outputs (its view; reward and statistics 0)."""
    if regenerate:
        reset(states[b], board_rngs[b], start_mode)
        if learner_seat < 0:
            seats[b] = randint(seat_rngs[b], 2)
        else:
            seats[b] = learner_seat
        reset_memory(opp_mems[b])
        reset_tracker(trackers[b])
        ep_return[b] = 0.0
    _write_view(
        b=b,
        states=states,
        seats=seats,
        trackers=trackers,
        obs=obs,
        state_out=state_out,
        seat_out=seat_out,
        mask_out=mask_out,
    )
    reward_out[b, 0] = 0.0
    done_out[b, 0] = is_done(states[b])
    ep_reward_out[b, 0] = 0.0
    outcome_out[b, 0] = 0
    suicide_out[b, 0] = False
    kill_out[b, 0] = False


@njit(cache=True)
def reset_games_nb(
    reset_mask,
    start_mode,
    learner_seat,
    states,
    seats,
    board_rngs,
    seat_rngs,
    opp_mems,
    trackers,
    ep_return,
    obs,
    state_out,
    seat_out,
    mask_out,
    reward_out,
    done_out,
    ep_reward_out,
    outcome_out,
    suicide_out,
    kill_out,
):
    """Regenerate the games with ``reset_mask[b]``; write the outputs of every game (reset or not)."""
    for b in range(states.shape[0]):
        _reset_row(
            b=b,
            regenerate=reset_mask[b],
            start_mode=start_mode,
            learner_seat=learner_seat,
            states=states,
            seats=seats,
            board_rngs=board_rngs,
            seat_rngs=seat_rngs,
            opp_mems=opp_mems,
            trackers=trackers,
            ep_return=ep_return,
            obs=obs,
            state_out=state_out,
            seat_out=seat_out,
            mask_out=mask_out,
            reward_out=reward_out,
            done_out=done_out,
            ep_reward_out=ep_reward_out,
            outcome_out=outcome_out,
            suicide_out=suicide_out,
            kill_out=kill_out,
        )


@njit(cache=True)
def dies_without_bombs_of(prev, a0, a1, owner, victim, cf, ws):
    """Replay the step from ``prev`` with the same actions after deleting ``owner``'s bombs (standing flames are
    kept; ``cf``: a scratch state, ``ws``: a sim workspace): True when ``victim`` still dies in it.

    The one rule behind ``suicide`` (``owner`` = the enemy, ``victim`` = the learner: the learner died and still
    dies without the enemy's bombs, i.e. by its own bombs or standing flames) and ``kill`` (``owner`` = the
    learner, ``victim`` = the enemy: the enemy died and would have survived without the learner's bombs).
    """
    for i in range(STATE_SIZE):
        cf[i] = prev[i]
    w = 0
    for k in range(prev[OFF_NBOMBS]):
        bo = OFF_BOMBS + k * BOMB_FIELDS
        if prev[bo + B_OWNER] == owner:
            c = prev[bo + B_ROW] * N + prev[bo + B_COL]
            if cf[OFF_BOARD + c] == BOMB:
                cf[OFF_BOARD + c] = PASSAGE
            continue
        wo = OFF_BOMBS + w * BOMB_FIELDS
        for f in range(BOMB_FIELDS):
            cf[wo + f] = prev[bo + f]
        w += 1
    cf[OFF_NBOMBS] = w
    step_ws(cf, a0, a1, ws)
    return cf[OFF_AGENTS + victim * AGENT_FIELDS + A_ALIVE] == 0


@njit(cache=True)
def is_suicide(prev, a0, a1, seat, cf, ws):
    """``seat`` died in the step from ``prev``: would it also have died without the enemy's bombs? (its own bombs
    or standing flames killed it). Used by the env and by :mod:`pomrl.evaluate`."""
    return dies_without_bombs_of(prev=prev, a0=a0, a1=a1, owner=1 - seat, victim=seat, cf=cf, ws=ws)


@njit(cache=True)
def is_kill(prev, a0, a1, seat, cf, ws):
    """The enemy of ``seat`` died in the step from ``prev``: would it have survived without ``seat``'s bombs?
    (``seat``'s bombs killed it, alone or with help). Used by the env and by :mod:`pomrl.evaluate`."""
    return not dies_without_bombs_of(prev=prev, a0=a0, a1=a1, owner=seat, victim=1 - seat, cf=cf, ws=ws)


@njit(cache=True)
def step_games_nb(
    actions,
    opp_kind,
    tie_mode,
    states,
    scratch,
    seats,
    opp_mems,
    opp_rngs,
    trackers,
    ep_return,
    ws,
    obs,
    state_out,
    seat_out,
    mask_out,
    reward_out,
    done_out,
    ep_reward_out,
    outcome_out,
    suicide_out,
    kill_out,
    opp_action_out=None,
):
    """One step of every game: the learner plays ``actions[b]`` from its seat, the opponent (kind ``opp_kind``)
    acts from the other seat on the same state; then sim step, learner reward, tracker update, features.

    A game that is already over is not stepped (reward 0, done, statistics 0) until it is reset.
    ``opp_action_out`` (optional, int64 [B]): the opponent's action in the step (0 for a game not stepped).
    """
    prev = scratch[0]
    cf = scratch[1]
    for b in range(states.shape[0]):
        s = states[b]
        seat = seats[b]
        reward_out[b, 0] = 0.0
        ep_reward_out[b, 0] = 0.0
        outcome_out[b, 0] = 0
        suicide_out[b, 0] = False
        kill_out[b, 0] = False
        if opp_action_out is not None:
            opp_action_out[b] = 0
        if is_done(s):
            done_out[b, 0] = True
            _write_view(
                b=b,
                states=states,
                seats=seats,
                trackers=trackers,
                obs=obs,
                state_out=state_out,
                seat_out=seat_out,
                mask_out=mask_out,
            )
            continue
        a = actions[b]
        if a < 0 or a >= NUM_ACTIONS:
            raise ValueError("action out of range 0..5")
        o = act(opp_kind, s, 1 - seat, opp_mems[b], opp_rngs[b])
        if opp_action_out is not None:
            opp_action_out[b] = o
        a0 = a if seat == 0 else o
        a1 = o if seat == 0 else a
        for i in range(STATE_SIZE):
            prev[i] = s[i]
        step_ws(s, a0, a1, ws)
        r = reward(s, seat, tie_mode)
        reward_out[b, 0] = r
        ep_return[b] += r
        update_tracker(trackers[b], prev, s, seat)
        _write_view(
            b=b,
            states=states,
            seats=seats,
            trackers=trackers,
            obs=obs,
            state_out=state_out,
            seat_out=seat_out,
            mask_out=mask_out,
        )
        d = is_done(s)
        done_out[b, 0] = d
        if d:
            ep_reward_out[b, 0] = ep_return[b]
            me = s[OFF_AGENTS + seat * AGENT_FIELDS + A_ALIVE] != 0
            en = s[OFF_AGENTS + (1 - seat) * AGENT_FIELDS + A_ALIVE] != 0
            outcome_out[b, 0] = 1 if (me and not en) else (-1 if (en and not me) else 0)
            if not me:
                suicide_out[b, 0] = is_suicide(prev=prev, a0=a0, a1=a1, seat=seat, cf=cf, ws=ws)
            if not en:
                kill_out[b, 0] = is_kill(prev=prev, a0=a0, a1=a1, seat=seat, cf=cf, ws=ws)


@njit(cache=True)
def step_reset_games_nb(
    actions,
    opp_kind,
    tie_mode,
    start_mode,
    learner_seat,
    states,
    scratch,
    seats,
    board_rngs,
    seat_rngs,
    opp_mems,
    opp_rngs,
    trackers,
    ep_return,
    ws,
    obs,
    state_out,
    seat_out,
    mask_out,
    reward_out,
    done_out,
    ep_reward_out,
    outcome_out,
    suicide_out,
    kill_out,
    opp_action_out,
    root_obs,
    root_state_out,
    root_seat_out,
    root_mask_out,
    root_reward_out,
    root_done_out,
    root_ep_reward_out,
    root_outcome_out,
    root_suicide_out,
    root_kill_out,
    root_opp_action_out,
):
    """:func:`step_games_nb` into the step's outputs; then, if the step ended games, regenerate them and write the
    ``root_*`` outputs: for the games ended those of :func:`reset_games_nb` (``opp_action`` 0), for the others a
    copy of the step's outputs (reward 0; :func:`reset_games_nb` would re-derive the same views from the same
    states). Returns the number of games reset; with 0 the ``root_*`` arrays are left unwritten."""
    step_games_nb(
        actions=actions,
        opp_kind=opp_kind,
        tie_mode=tie_mode,
        states=states,
        scratch=scratch,
        seats=seats,
        opp_mems=opp_mems,
        opp_rngs=opp_rngs,
        trackers=trackers,
        ep_return=ep_return,
        ws=ws,
        obs=obs,
        state_out=state_out,
        seat_out=seat_out,
        mask_out=mask_out,
        reward_out=reward_out,
        done_out=done_out,
        ep_reward_out=ep_reward_out,
        outcome_out=outcome_out,
        suicide_out=suicide_out,
        kill_out=kill_out,
        opp_action_out=opp_action_out,
    )
    n = 0
    for b in range(states.shape[0]):
        n += done_out[b, 0]
    if n == 0:
        return 0
    for b in range(states.shape[0]):
        if not done_out[b, 0]:
            root_obs[b] = obs[b]
            root_state_out[b] = state_out[b]
            root_seat_out[b] = seat_out[b]
            root_mask_out[b] = mask_out[b]
            root_reward_out[b, 0] = 0.0
            root_done_out[b, 0] = False
            root_ep_reward_out[b, 0] = ep_reward_out[b, 0]
            root_outcome_out[b, 0] = outcome_out[b, 0]
            root_suicide_out[b, 0] = suicide_out[b, 0]
            root_kill_out[b, 0] = kill_out[b, 0]
            root_opp_action_out[b] = opp_action_out[b]
            continue
        _reset_row(
            b=b,
            regenerate=True,
            start_mode=start_mode,
            learner_seat=learner_seat,
            states=states,
            seats=seats,
            board_rngs=board_rngs,
            seat_rngs=seat_rngs,
            opp_mems=opp_mems,
            trackers=trackers,
            ep_return=ep_return,
            obs=root_obs,
            state_out=root_state_out,
            seat_out=root_seat_out,
            mask_out=root_mask_out,
            reward_out=root_reward_out,
            done_out=root_done_out,
            ep_reward_out=root_ep_reward_out,
            outcome_out=root_outcome_out,
            suicide_out=root_suicide_out,
            kill_out=root_kill_out,
        )
        root_opp_action_out[b] = 0
    return n


def view_outputs(out: SimpleNamespace, prefix: str = "") -> dict[str, np.ndarray]:
    """The output arrays of :func:`new_outputs` under the keyword names of :func:`reset_games_nb` /
    :func:`step_games_nb` (both write the same ten; ``safe_mask`` and ``opp_action`` are filled apart), each name
    preceded by ``prefix`` (``"root_"``: the second set of :func:`step_reset_games_nb`)."""
    return {
        prefix + "obs": out.obs,
        prefix + "state_out": out.state,
        prefix + "seat_out": out.seat,
        prefix + "mask_out": out.mask,
        prefix + "reward_out": out.reward,
        prefix + "done_out": out.done,
        prefix + "ep_reward_out": out.ep_reward,
        prefix + "outcome_out": out.outcome,
        prefix + "suicide_out": out.suicide,
        prefix + "kill_out": out.kill,
    }


def reset_games(g: SimpleNamespace, mask: np.ndarray | None = None) -> SimpleNamespace:
    """Reset the games where ``mask`` (bool [B]) is true (all when None); the outputs of all B games."""
    out = new_outputs(g.num_envs)
    if mask is None:
        mask = np.ones(g.num_envs, dtype=np.bool_)
    reset_games_nb(
        reset_mask=mask,
        start_mode=g.start_mode,
        learner_seat=g.learner_seat,
        states=g.states,
        seats=g.seats,
        board_rngs=g.board_rngs,
        seat_rngs=g.seat_rngs,
        opp_mems=g.opp_mems,
        trackers=g.trackers,
        ep_return=g.ep_return,
        **view_outputs(out),
    )
    if g.want_safe_mask:
        safe_action_mask_batch(out.state, out.seat, g.safe_mem, out.safe_mask)
    return out


def step_games(g: SimpleNamespace, actions: np.ndarray) -> SimpleNamespace:
    """Step all games with the learner actions ``actions`` (int64 [B]); the outputs of all B games."""
    out = new_outputs(g.num_envs)
    step_games_nb(
        actions=actions,
        opp_kind=g.opp_kind,
        tie_mode=g.tie_mode,
        states=g.states,
        scratch=g.scratch,
        seats=g.seats,
        opp_mems=g.opp_mems,
        opp_rngs=g.opp_rngs,
        trackers=g.trackers,
        ep_return=g.ep_return,
        ws=g.ws,
        **view_outputs(out),
        opp_action_out=out.opp_action,
    )
    if g.want_safe_mask:
        safe_action_mask_batch(out.state, out.seat, g.safe_mem, out.safe_mask)
    return out


def step_reset_games(g: SimpleNamespace, actions: np.ndarray) -> tuple[SimpleNamespace, SimpleNamespace | None]:
    """:func:`step_games`, then a reset of the games that the step ended, in one compiled call
    (:func:`step_reset_games_nb`): the step's outputs of all B games, and the outputs after the reset (those of
    :func:`reset_games` with the ended games as mask, except ``opp_action``, which keeps the step's value on the
    games not reset), or None when no game ended."""
    out, root = new_outputs(g.num_envs), new_outputs(g.num_envs)
    n = step_reset_games_nb(
        actions=actions,
        opp_kind=g.opp_kind,
        tie_mode=g.tie_mode,
        start_mode=g.start_mode,
        learner_seat=g.learner_seat,
        states=g.states,
        scratch=g.scratch,
        seats=g.seats,
        board_rngs=g.board_rngs,
        seat_rngs=g.seat_rngs,
        opp_mems=g.opp_mems,
        opp_rngs=g.opp_rngs,
        trackers=g.trackers,
        ep_return=g.ep_return,
        ws=g.ws,
        **view_outputs(out),
        opp_action_out=out.opp_action,
        **view_outputs(root, "root_"),
        root_opp_action_out=root.opp_action,
    )
    if g.want_safe_mask:
        safe_action_mask_batch(out.state, out.seat, g.safe_mem, out.safe_mask)
        if n:
            safe_action_mask_batch(root.state, root.seat, g.safe_mem, root.safe_mask)
    return out, (root if n else None)


RESTART_KEYS = ("obs", "state", "seat", "mask", "safe_mask")  # what a fresh game replaces in a step's outputs


def step_restart_games(g: SimpleNamespace, actions: np.ndarray) -> SimpleNamespace:
    """:func:`step_reset_games` for a caller that plays on: the step's outputs of all B games, where each game the
    step ended has its fresh game's ``RESTART_KEYS`` (observation, state, seat, action and safe masks) in place of
    its final ones; the step's reward, done, outcome and episode figures stay those of the ended game."""
    out, root = step_reset_games(g, actions)
    if root is not None:
        done = out.done[:, 0]
        for key in RESTART_KEYS:
            getattr(out, key)[done] = getattr(root, key)[done]
    return out
