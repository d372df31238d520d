"""``MiniPommermanEnv``: B games of 2-player 8x8 Mini-Pommerman as one batched TorchRL env."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase, is_tensor_collection
from tensordict.utils import expand_as_right
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from ..features.danger import DANGER_PLANES_MAX, with_danger_planes
from ..features.planes import NUM_PLANES
from ..sim.constants import NUM_ACTIONS, STATE_SIZE, N
from .games import make_games, reset_games, seed_games, step_games, step_reset_games
from .render import render_ansi, render_rgb

OBS_KEYS = ("observation", "state", "seat", "action_mask", "episode_reward", "outcome", "suicide", "kill")


class MiniPommermanEnv(EnvBase):
    """B games of Mini-Pommerman (OneVsOne-v0 rules, 8x8, 2 players) against a built-in opponent.

    Keyword Args:
        num_envs (int): the number of games held (the env's ``batch_size`` is ``[num_envs]``). Defaults to 1.
        opponent (str): the opponent's kind, ``"static"`` (always Stop), ``"random"`` (uniform over the 6 actions),
            ``"simple"`` (the reference SimpleAgent) or ``"safe_random"``. Defaults to ``"static"``.
        start_mode (str): ``"reference"`` (agent 0 at (1,1), agent 1 at (6,6)) or ``"random_corners"`` (the
            paper: the board goes through a random symmetry of the square each episode). Defaults to
            ``"random_corners"``.
        tie_mode (str): ``"reference"`` (a double death before step 800 gives 0) or ``"paper"`` (every tie
            gives -1). Defaults to ``"paper"``.
        learner_seat (str or int): ``"random"`` (drawn per episode) or a fixed seat 0 / 1. Defaults to
            ``"random"``.
        seed (int): the seed of every random stream (boards, seats, the opponent's draws). Defaults to 0.
        device: the device of the output tensors. Defaults to ``"cpu"``.
        safe_mask (bool): also emit ``"safe_mask"`` (bool ``[B, 6]``): the learner's actions that the known bombs
            and flames do not make fatal, with safe_random's fallbacks, never empty
            (:func:`pomrl.agents.safe_random.safe_action_mask`; costs one safe_random decision per game and step;
            ``model.action_filter: safe``). Defaults to False.
        opponent_action (bool): also emit ``"opponent_action"`` (int64 ``[B]``): the action the opponent took in
            the step that led here (0 after a reset; the learned opponent model trains on it). Defaults to False.
        danger_planes (int): ``K`` in ``0..15``: the observation carries ``28 + K`` planes, the 28 followed by the
            ``K`` danger planes of the state (:func:`pomrl.features.danger.with_danger_planes`, what
            ``model.danger_planes`` networks read, e.g. students of ``pomrl.distill``). Defaults to 0 (the paper's
            28 planes).

    The learner plays the seat given by ``"seat"`` (agent id 0 or 1); the opponent plays the other seat and acts
    inside :meth:`_step`, on the same state as the learner (simultaneous moves). The observation is the 28 planes
    of :mod:`pomrl.features` for the learner's seat (then the ``danger_planes``, if any); ``"state"`` is the
    compact int16 game state of :mod:`pomrl.sim` (what a planner needs: stepping it with ``pomrl.sim.core.step``
    and the two actions gives the next ``"state"``). ``"action_mask"`` marks the actions that are not obviously
    pointless (:func:`pomrl.features.action_mask`); the env accepts every action.

    Every game end is ``terminated=True`` (a death or the 800-step limit, whose -1 reward is final);
    ``truncated`` is always False. ``episode_reward`` (the learner's return), ``outcome`` (+1 win, -1 loss, 0 tie)
    ``suicide`` (the learner died and would also have died without the opponent's bombs, see docs/env.md) and
    ``kill`` (the opponent died and would have survived without the learner's bombs) are written on the step
    that ends an episode and are 0 elsewhere. Partial resets follow torchrl's
    ``"_reset"`` mask; a game that is over and not reset stays as it is.

    Specs:
        >>> env = MiniPommermanEnv(num_envs=4)
        >>> for spec_name, spec in (*env.output_spec.items(), *env.input_spec.items()):
        ...     for key, leaf in spec.items():
        ...         print(f"{spec_name:22s} {key:15s} {type(leaf).__name__:20s} {tuple(leaf.shape)} {leaf.dtype}")
        full_observation_spec  observation     BoundedContinuous    (4, 28, 8, 8) torch.float32
        full_observation_spec  state           UnboundedDiscrete    (4, 527) torch.int16
        full_observation_spec  seat            Categorical          (4,) torch.int64
        full_observation_spec  action_mask     Categorical          (4, 6) torch.bool
        full_observation_spec  episode_reward  UnboundedContinuous  (4, 1) torch.float32
        full_observation_spec  outcome         BoundedDiscrete      (4, 1) torch.int64
        full_observation_spec  suicide         Categorical          (4, 1) torch.bool
        full_observation_spec  kill            Categorical          (4, 1) torch.bool
        full_reward_spec       reward          UnboundedContinuous  (4, 1) torch.float32
        full_done_spec         done            Categorical          (4, 1) torch.bool
        full_done_spec         terminated      Categorical          (4, 1) torch.bool
        full_done_spec         truncated       Categorical          (4, 1) torch.bool
        full_action_spec       action          Categorical          (4,) torch.int64
        >>> env.full_observation_spec["observation"].space.low.min().item(), env.action_spec.n
        (0.0, 6)

    Examples:
        >>> from pomrl.envs import MiniPommermanEnv
        >>> env = MiniPommermanEnv(num_envs=4, opponent="random", seed=1)
        >>> td = env.rollout(10)
        >>> td.batch_size
        torch.Size([4, 10])
        >>> td["next", "observation"].shape, td["next", "observation"].dtype
        (torch.Size([4, 10, 28, 8, 8]), torch.float32)
        >>> sorted(td["next"].keys())  # doctest: +NORMALIZE_WHITESPACE
        ['action_mask', 'done', 'episode_reward', 'kill', 'observation', 'outcome', 'reward', 'seat', 'state',
         'suicide', 'terminated', 'truncated']
        >>> print(env.render(mode="ansi").splitlines()[0])  # doctest: +SKIP
        . + # . . . # .
    """

    batch_locked = True

    def __init__(
        self,
        *,
        num_envs: int = 1,
        opponent: str = "static",
        start_mode: str = "random_corners",
        tie_mode: str = "paper",
        learner_seat: str | int = "random",
        seed: int = 0,
        device: Any = "cpu",
        safe_mask: bool = False,
        opponent_action: bool = False,
        danger_planes: int = 0,
    ):
        k = danger_planes
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 0 <= k <= DANGER_PLANES_MAX:
            raise ValueError(f"danger_planes must be an integer in 0..{DANGER_PLANES_MAX}, got {k!r}")
        extra = {"safe_mask": safe_mask, "opponent_action": opponent_action}
        self.games = make_games(num_envs, opponent, start_mode, tie_mode, learner_seat, seed, **extra)
        self.safe_mask, self.opponent_action = bool(safe_mask), bool(opponent_action)
        self.danger_planes = int(k)
        self.opponent = opponent
        self.start_mode = start_mode
        self.tie_mode = tie_mode
        self.learner_seat = learner_seat
        B = self.games.num_envs
        super().__init__(device=device, batch_size=torch.Size([B]))
        self._make_specs(B)
        self._on_cpu = self.device is not None and self.device.type == "cpu"
        self._started = False

    def _make_specs(self, B: int) -> None:
        dev = self.device
        self.full_observation_spec = Composite(
            observation=Bounded(
                0.0, 1.0, shape=(B, NUM_PLANES + self.danger_planes, N, N), dtype=torch.float32, device=dev
            ),
            state=Unbounded(shape=(B, STATE_SIZE), dtype=torch.int16, device=dev),
            seat=Categorical(2, shape=(B,), dtype=torch.int64, device=dev),
            action_mask=Categorical(2, shape=(B, NUM_ACTIONS), dtype=torch.bool, device=dev),
            episode_reward=Unbounded(shape=(B, 1), dtype=torch.float32, device=dev),
            outcome=Bounded(-1, 1, shape=(B, 1), dtype=torch.int64, device=dev),
            suicide=Categorical(2, shape=(B, 1), dtype=torch.bool, device=dev),
            kill=Categorical(2, shape=(B, 1), dtype=torch.bool, device=dev),
            shape=(B,),
            device=dev,
        )
        if self.safe_mask:
            self.full_observation_spec["safe_mask"] = Categorical(
                2, shape=(B, NUM_ACTIONS), dtype=torch.bool, device=dev
            )
        if self.opponent_action:
            self.full_observation_spec["opponent_action"] = Categorical(
                NUM_ACTIONS, shape=(B,), dtype=torch.int64, device=dev
            )
        self.action_spec = Categorical(NUM_ACTIONS, shape=(B,), dtype=torch.int64, device=dev)
        self.reward_spec = Unbounded(shape=(B, 1), dtype=torch.float32, device=dev)
        self.full_done_spec = Composite(
            done=Categorical(2, shape=(B, 1), dtype=torch.bool, device=dev),
            terminated=Categorical(2, shape=(B, 1), dtype=torch.bool, device=dev),
            truncated=Categorical(2, shape=(B, 1), dtype=torch.bool, device=dev),
            shape=(B,),
            device=dev,
        )

    # ---- torchrl hooks ----
    def _set_seed(self, seed: int | None) -> None:
        """Re-derive every random stream from ``seed`` (None keeps the current streams); applies from the next reset."""
        if seed is not None:
            seed_games(self.games, seed)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None
        if self._started and tensordict is not None:
            r = tensordict.get("_reset", None)
            if r is not None:
                mask = np.ascontiguousarray(r.reshape(-1).cpu().numpy(), dtype=np.bool_)
        out = reset_games(self.games, mask)
        self._started = True
        return self._to_td(out, with_reward=False)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self._to_td(step_games(self.games, self._actions(tensordict)), with_reward=True)

    def _step_proc_data(self, next_tensordict_out: TensorDictBase) -> TensorDictBase:
        """torchrl's post-processing of a step's output (each reward viewed to its spec's shape, missing done keys
        completed) leaves this env's outputs unchanged: :meth:`_to_td` writes the reward and every done key at the
        spec's shapes (tested against :meth:`EnvBase._step_proc_data`), so it is skipped (docs/env.md, "Speed");
        with ``run_type_checks`` set, torchrl's own runs (with its type checks)."""
        if self.run_type_checks:
            return super()._step_proc_data(next_tensordict_out)
        return next_tensordict_out

    def _actions(self, tensordict: TensorDictBase) -> np.ndarray:
        """The learner actions of ``tensordict`` as the int64 ``[B]`` array the compiled step reads."""
        a = tensordict.get("action")
        if a.shape != (self.games.num_envs,):
            a = a.reshape(self.games.num_envs)
        return np.ascontiguousarray(a.cpu().numpy(), dtype=np.int64)

    def _step_and_maybe_reset(self, tensordict: TensorDictBase) -> tuple[TensorDictBase, TensorDictBase]:
        """:meth:`~torchrl.envs.EnvBase.step_and_maybe_reset` with the games that the step ends reset by the
        compiled step itself (:func:`~pomrl.envs.games.step_reset_games`) and their rows written straight into
        the root: no ``reset`` call with a ``"_reset"`` mask, no :meth:`TensorDict.where` merge over every key.

        The result is the base class's, entry for entry (tested): ``next`` holds the step's own (terminal)
        observation, reward and done; the root holds the reset view for the games ended and the ``next`` view for
        the others, and the entries that a reset does not write (``"action"``, a policy's outputs) are zeroed on
        the rows reset (torchrl's ``pad=0``). The step is :meth:`~torchrl.envs.EnvBase.step`'s own path (shape
        check, :meth:`_step_proc_data`, ``"next"`` set in place); when the step ended games, ``step_mdp`` is
        skipped too (the reset view replaces what it would carry from ``next``; the root's other entries are
        taken from the root, less ``_NOT_CARRIED``), unless post-step-mdp hooks need its output; a tensordict
        that needs its other paths (a ``"_step"`` mask, a preset ``"next"``) takes the base class's method.
        """
        if "_step" in tensordict.keys() or "next" in tensordict.keys():
            return super()._step_and_maybe_reset(tensordict)
        if tensordict.device != self.device:
            tensordict = tensordict.to(self.device)
        self._assert_tensordict_shape(tensordict)
        out, reset_out = step_reset_games(self.games, self._actions(tensordict))
        tensordict.set("next", self._step_proc_data(self._to_td(out, with_reward=True)))
        if reset_out is not None and self._post_step_mdp_hooks is None:
            # the reset view rewrites every entry that step_mdp would carry from "next", so step_mdp is skipped:
            # the root's other entries (those step_mdp keeps) are read from the root itself
            tensordict_ = tensordict
        else:
            tensordict_ = self._step_mdp(tensordict)
            if self._post_step_mdp_hooks is not None:
                tensordict, tensordict_ = self._post_step_mdp_hooks(tensordict, tensordict_)
        if reset_out is not None:
            ended = torch.from_numpy(out.done).reshape(self.batch_size).to(self.device)
            tensordict_ = self._to_td(reset_out, with_reward=False, rest=(tensordict_, ended))
        return tensordict, tensordict_

    def _to_td(self, out, with_reward: bool, rest: tuple | None = None) -> TensorDictBase:
        """The TensorDict of the outputs ``out`` of :mod:`pomrl.envs.games` (with ``"reward"`` if ``with_reward``);
        ``rest = (td, rows)``: also ``td``'s other entries, zeroed on the rows ``rows`` (bool ``[B]``)."""
        done = torch.from_numpy(out.done)
        obs = out.obs
        if self.danger_planes:  # the danger planes of the same states (pomrl.features.danger), after the 28
            obs = with_danger_planes(obs, out.state, self.danger_planes)
        src = {
            "observation": torch.from_numpy(obs),
            "state": torch.from_numpy(out.state),
            "seat": torch.from_numpy(out.seat),
            "action_mask": torch.from_numpy(out.mask),
            "episode_reward": torch.from_numpy(out.ep_reward),
            "outcome": torch.from_numpy(out.outcome),
            "suicide": torch.from_numpy(out.suicide),
            "kill": torch.from_numpy(out.kill),
            "done": done,
            "terminated": done.clone(),
            "truncated": torch.zeros_like(done),
        }
        if with_reward:
            src["reward"] = torch.from_numpy(out.reward)
        if self.safe_mask:
            src["safe_mask"] = torch.from_numpy(out.safe_mask)
        if self.opponent_action:
            src["opponent_action"] = torch.from_numpy(out.opp_action)
        if rest is not None:
            td, rows = rest
            for key, value in td.items():
                if key not in src and key not in _NOT_CARRIED:
                    src[key] = _zero_rows(value, rows)
        if self._on_cpu:
            # the arrays are fresh CPU arrays of the spec'd shapes: skip tensordict's per-key validation
            return TensorDict._new_unsafe(src, batch_size=self.batch_size, device=self.device)
        return TensorDict(src, batch_size=self.batch_size, device=self.device)

    # ---- extras ----
    def render(self, mode: str = "ansi", index: int = 0):
        """Draw game ``index``: ``mode="ansi"`` gives text (:func:`pomrl.sim.ascii.render`), ``"rgb_array"`` an
        ``[H, W, 3]`` uint8 image."""
        if not 0 <= index < self.games.num_envs:
            raise ValueError(f"index {index} out of range for {self.games.num_envs} games")
        s = self.games.states[index]
        if mode == "ansi":
            return render_ansi(s, int(self.games.seats[index]))
        if mode == "rgb_array":
            return render_rgb(s)
        raise ValueError(f"unknown render mode {mode!r}; expected 'ansi' or 'rgb_array'")


#: the root entries that torchrl's step_mdp does not carry to the next root (besides the observation and done
#: entries, which the reset view rewrites): the step's output, the reward, a reset mask
_NOT_CARRIED = frozenset(("next", "reward", "_reset"))


def _zero_rows(value, rows: torch.Tensor):
    """``value`` (a tensor, or a tensordict of them, over the env's batch) with the rows ``rows`` (bool ``[B]``)
    set to 0: what torchrl's partial reset (``TensorDict.where(..., pad=0)``) leaves in an entry that the reset
    does not write."""
    if is_tensor_collection(value):
        return value.apply(lambda x: _zero_rows(x, rows))
    return value.masked_fill(expand_as_right(rows, value), 0)


def make_env(cfg_or_kwargs: Mapping | None = None, **overrides) -> MiniPommermanEnv:
    """Build a :class:`MiniPommermanEnv` from a mapping (a Hydra ``env`` config or a dict) plus keyword overrides.

    Recognised keys: ``num_envs, opponent, start_mode, tie_mode, learner_seat, seed, device, safe_mask,
    opponent_action, danger_planes``. ``max_steps`` may be
    present but must be 800 (fixed by the rules). An ``opponent`` given as a mapping with a ``name`` (the
    ``pomrl/conf/opp`` group) is accepted. Unknown keys raise ValueError.
    """
    kw: dict[str, Any] = {}
    if cfg_or_kwargs is not None:
        if not isinstance(cfg_or_kwargs, Mapping) and not hasattr(cfg_or_kwargs, "items"):
            raise ValueError(f"make_env expects a mapping of env options, got {type(cfg_or_kwargs).__name__}")
        kw.update(dict(cfg_or_kwargs.items()))
    kw.update(overrides)
    max_steps = kw.pop("max_steps", 800)
    if max_steps != 800:
        raise ValueError(f"max_steps is fixed at 800 by the rules, got {max_steps!r}")
    opp = kw.get("opponent")
    if opp is not None and not isinstance(opp, str) and hasattr(opp, "get"):
        kw["opponent"] = opp.get("name")
    allowed = {
        "num_envs", "opponent", "start_mode", "tie_mode", "learner_seat", "seed", "device", "safe_mask",
        "opponent_action", "danger_planes",
    }  # fmt: skip
    unknown = sorted(set(kw) - allowed)
    if unknown:
        raise ValueError(f"unknown env option(s) {unknown}; expected some of {sorted(allowed)}")
    return MiniPommermanEnv(**kw)
