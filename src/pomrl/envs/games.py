"""The compiled hot path shared by :class:`~pomrl.envs.MiniPommermanEnv` and the Gymnasium env: B games held as
numpy arrays, reset and stepped (learner action + opponent action + sim step + rewards + trackers + features)
by one ``@njit`` call each. No torch here.

Per-game randomness comes from three splitmix streams per game (:mod:`pomrl.sim.rng`), all derived from one seed
by :func:`make_games` / :func:`seed_games`: ``board_rngs`` (board generation), ``seat_rngs`` (the learner's seat
per episode) and ``opp_rngs`` (the opponent's own draws). Same seed, same games, same opponent moves.

The compiled kernels take their arrays in named bundles rather than twenty positional arrays: a :class:`GameConfig`
(the integer codes: opponent kind, start mode, tie mode, learner seat), a :class:`GameArrays` (the games' state and
scratch) and a :class:`GameOutputs` (what one reset or step writes); :class:`Games` holds the first two.
"""

from __future__ import annotations

from typing import NamedTuple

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


class GameConfig(NamedTuple):
    """The integer codes of a batch of games (the same for every game)."""

    opp_kind: int  #: the opponent's agent kind (:data:`pomrl.agents.OPPONENTS`, via ``opponent_id``)
    start_mode: int  #: the board generation mode (:data:`pomrl.sim.constants.START_MODES`)
    tie_mode: int  #: the reward of a tie (:data:`pomrl.sim.constants.TIE_MODES`)
    learner_seat: int  #: the learner's seat, 0 or 1, or SEAT_RANDOM (drawn per episode)


class GameArrays(NamedTuple):
    """The state of ``B`` games (leading axis = game) and the step's scratch memory."""

    states: np.ndarray  #: int16 [B, S], the simulator states
    seats: np.ndarray  #: int64 [B], the learner's seat in each game
    opp_mems: np.ndarray  #: int16 [B, M], the opponent agents' memories
    trackers: np.ndarray  #: int16 [B, T], the feature trackers (:mod:`pomrl.features.planes`)
    ep_return: np.ndarray  #: float32 [B], the learner's return so far in the episode
    board_rngs: np.ndarray  #: uint64 [B, 1], board generation streams
    seat_rngs: np.ndarray  #: uint64 [B, 1], the learner's seat per episode
    opp_rngs: np.ndarray  #: uint64 [B, 1], the opponent's own draws
    scratch: np.ndarray  #: int16 [2, S], the previous state and a counterfactual state (suicide / kill rules)
    ws: np.ndarray  #: the simulator workspace (:func:`pomrl.sim.core.new_workspace`)


class GameOutputs(NamedTuple):
    """The outputs of one reset or step of ``B`` games."""

    obs: np.ndarray  #: float32 [B, planes, N, N], the learner's features
    state: np.ndarray  #: int16 [B, S], a copy of the states
    seat: np.ndarray  #: int64 [B]
    mask: np.ndarray  #: bool [B, 6], the learner's legal actions
    reward: np.ndarray  #: float32 [B, 1], the learner's reward of the step
    done: np.ndarray  #: bool [B, 1]
    ep_reward: np.ndarray  #: float32 [B, 1], the episode's return on its last step, else 0
    outcome: np.ndarray  #: int64 [B, 1], +1 win / -1 loss / 0 on the last step, else 0
    suicide: np.ndarray  #: bool [B, 1], the learner died by its own bombs / flames (last step)
    kill: np.ndarray  #: bool [B, 1], the learner's bombs killed the enemy (last step)
    safe_mask: np.ndarray  #: bool [B, 6], safe_random's safe actions of the learner (when asked for)
    opp_action: np.ndarray  #: int64 [B], the opponent's action in the step (0 for a game not stepped)


class Games:
    """``num_envs`` games: ``config`` (a :class:`GameConfig`), ``arrays`` (a :class:`GameArrays`), and the Python
    side's options ``want_safe_mask`` / ``want_opp_action`` and ``safe_mem`` (scratch of the safe mask)."""

    def __init__(
        self, num_envs: int, config: GameConfig, arrays: GameArrays, want_safe_mask: bool, want_opp_action: bool
    ):
        self.num_envs = num_envs
        self.config = config
        self.arrays = arrays
        self.want_safe_mask = want_safe_mask
        self.want_opp_action = want_opp_action
        self.safe_mem = np.zeros(MEMORY_SIZE, dtype=np.int16)

    @property
    def states(self) -> np.ndarray:
        """The simulator states ``[B, S]`` (the array itself: writing into it changes the games)."""
        return self.arrays.states

    @property
    def seats(self) -> np.ndarray:
        """The learner's seats ``[B]``."""
        return self.arrays.seats


def make_games(
    num_envs: int,
    opponent: str = "static",
    start_mode: str = "random_corners",
    tie_mode: str = "paper",
    learner_seat="random",
    seed: int = 0,
    safe_mask: bool = False,
    opponent_action: bool = False,
) -> Games:
    """Allocate the arrays of ``num_envs`` games (not yet reset; call :func:`reset_games`). ``safe_mask`` /
    ``opponent_action``: also fill the outputs ``safe_mask`` (safe_random's safe actions of the learner,
    :func:`pomrl.agents.safe_random.safe_action_mask`) / ``opp_action`` (the opponent's action in the step)."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    B = int(num_envs)
    config = GameConfig(
        opp_kind=opponent_id(opponent),
        start_mode=start_mode_id(start_mode),
        tie_mode=tie_mode_id(tie_mode),
        learner_seat=learner_seat_id(learner_seat),
    )
    arrays = GameArrays(
        states=np.zeros((B, STATE_SIZE), dtype=np.int16),
        seats=np.zeros(B, dtype=np.int64),
        opp_mems=np.zeros((B, MEMORY_SIZE), dtype=np.int16),
        trackers=np.zeros((B, TRACKER_SIZE), dtype=np.int16),
        ep_return=np.zeros(B, dtype=np.float32),
        board_rngs=np.zeros((B, 1), dtype=np.uint64),
        seat_rngs=np.zeros((B, 1), dtype=np.uint64),
        opp_rngs=np.zeros((B, 1), dtype=np.uint64),
        scratch=np.zeros((2, STATE_SIZE), dtype=np.int16),
        ws=new_workspace(),
    )
    g = Games(B, config, arrays, want_safe_mask=bool(safe_mask), want_opp_action=bool(opponent_action))
    seed_games(g, seed)
    return g


def seed_games(g: Games, seed: int) -> None:
    """Derive every random stream of ``g`` from ``seed`` (in place; takes effect at the next reset of each game)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    B = g.num_envs
    st = make_rngs(int(seed) % (2**63), 3 * B)
    g.arrays.board_rngs[:] = st[:B]
    g.arrays.seat_rngs[:] = st[B : 2 * B]
    g.arrays.opp_rngs[:] = st[2 * B :]


def new_outputs(B: int) -> GameOutputs:
    """Fresh output arrays for one reset or step of ``B`` games (fresh, so tensors may share their memory)."""
    return GameOutputs(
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


# The compiled entry points (reset_games_nb, step_games_nb) take the bundles above and rebuild them in their first
# lines: the Python side passes them as plain tuples, ``tuple(bundle)``, because numba types a plain tuple of arrays
# through its fast C path and a NamedTuple through a slow Python path (tens of microseconds a call, a sizeable share
# of one batched step); a NamedTuple is accepted too.


@njit(cache=True)
def _write_view(g, out, b):
    s = g.states[b]
    seat = g.seats[b]
    featurize_flat(s, g.trackers[b], seat, out.obs[b].reshape(NUM_PLANES * NCELLS))
    action_mask(s, seat, out.mask[b])
    for i in range(STATE_SIZE):
        out.state[b, i] = s[i]
    out.seat[b] = seat


@njit(cache=True)
def reset_games_nb(config, arrays, reset_mask, outputs):
    """Regenerate the games of ``arrays`` (a :class:`GameArrays`) with ``reset_mask[b]`` (``config``: a
    :class:`GameConfig`); write the :class:`GameOutputs` ``outputs`` of every game (reset or not)."""
    cfg = GameConfig(*config)
    g = GameArrays(*arrays)
    out = GameOutputs(*outputs)
    for b in range(g.states.shape[0]):
        if reset_mask[b]:
            reset(g.states[b], g.board_rngs[b], cfg.start_mode)
            if cfg.learner_seat == SEAT_RANDOM:
                g.seats[b] = randint(g.seat_rngs[b], 2)
            else:
                g.seats[b] = cfg.learner_seat
            reset_memory(g.opp_mems[b])
            reset_tracker(g.trackers[b])
            g.ep_return[b] = 0.0
        _write_view(g, out, b)
        out.reward[b, 0] = 0.0
        out.done[b, 0] = is_done(g.states[b])
        out.ep_reward[b, 0] = 0.0
        out.outcome[b, 0] = 0
        out.suicide[b, 0] = False
        out.kill[b, 0] = False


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
    return dies_without_bombs_of(prev, a0, a1, 1 - seat, seat, cf, ws)


@njit(cache=True)
def is_kill(prev, a0, a1, seat, cf, ws):
    """The enemy of ``seat`` died in the step from ``prev``: would it have survived without ``seat``'s bombs?
    (``seat``'s bombs killed it, alone or with help). Used by the env and by :mod:`pomrl.evaluate`."""
    return not dies_without_bombs_of(prev, a0, a1, seat, 1 - seat, cf, ws)


@njit(cache=True)
def step_games_nb(config, arrays, actions, outputs):
    """One step of every game of ``arrays`` (bundles as in :func:`reset_games_nb`): the learner plays
    ``actions[b]`` from its seat, the opponent (kind ``config.opp_kind``) acts from the other seat on the same
    state; then sim step, learner reward, tracker update, features, into ``outputs``.

    A game that is already over is not stepped (reward 0, done, statistics 0) until it is reset.
    ``outputs.opp_action``: the opponent's action in the step (0 for a game not stepped).
    """
    cfg = GameConfig(*config)
    g = GameArrays(*arrays)
    out = GameOutputs(*outputs)
    prev = g.scratch[0]
    cf = g.scratch[1]
    ws = g.ws
    for b in range(g.states.shape[0]):
        s = g.states[b]
        seat = g.seats[b]
        out.reward[b, 0] = 0.0
        out.ep_reward[b, 0] = 0.0
        out.outcome[b, 0] = 0
        out.suicide[b, 0] = False
        out.kill[b, 0] = False
        out.opp_action[b] = 0
        if is_done(s):
            out.done[b, 0] = True
            _write_view(g, out, b)
            continue
        a = actions[b]
        if a < 0 or a >= NUM_ACTIONS:
            raise ValueError("action out of range 0..5")
        o = act(cfg.opp_kind, s, 1 - seat, g.opp_mems[b], g.opp_rngs[b])
        out.opp_action[b] = o
        a0 = a if seat == 0 else o
        a1 = o if seat == 0 else a
        for i in range(STATE_SIZE):
            prev[i] = s[i]
        step_ws(s, a0, a1, ws)
        r = reward(s, seat, cfg.tie_mode)
        out.reward[b, 0] = r
        g.ep_return[b] += r
        update_tracker(g.trackers[b], prev, s, seat)
        _write_view(g, out, b)
        d = is_done(s)
        out.done[b, 0] = d
        if d:
            out.ep_reward[b, 0] = g.ep_return[b]
            me = s[OFF_AGENTS + seat * AGENT_FIELDS + A_ALIVE] != 0
            en = s[OFF_AGENTS + (1 - seat) * AGENT_FIELDS + A_ALIVE] != 0
            out.outcome[b, 0] = 1 if (me and not en) else (-1 if (en and not me) else 0)
            if not me:
                out.suicide[b, 0] = is_suicide(prev, a0, a1, seat, cf, ws)
            if not en:
                out.kill[b, 0] = is_kill(prev, a0, a1, seat, cf, ws)


def reset_games(g: Games, mask: np.ndarray | None = None) -> GameOutputs:
    """Reset the games where ``mask`` (bool [B]) is true (all when None); the outputs of all B games."""
    out = new_outputs(g.num_envs)
    if mask is None:
        mask = np.ones(g.num_envs, dtype=np.bool_)
    reset_games_nb(tuple(g.config), tuple(g.arrays), mask, tuple(out))
    if g.want_safe_mask:
        safe_action_mask_batch(out.state, out.seat, g.safe_mem, out.safe_mask)
    return out


def step_games(g: Games, actions: np.ndarray) -> GameOutputs:
    """Step all games with the learner actions ``actions`` (int64 [B]); the outputs of all B games."""
    out = new_outputs(g.num_envs)
    step_games_nb(tuple(g.config), tuple(g.arrays), actions, tuple(out))
    if g.want_safe_mask:
        safe_action_mask_batch(out.state, out.seat, g.safe_mem, out.safe_mask)
    return out
