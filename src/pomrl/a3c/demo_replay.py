"""Demonstration replay (``algo.demo_replay``): the demonstrators' planner decisions kept in a ring buffer shared
by every worker process, replayed as an extra imitation term (DQfD; the paper's "demonstrator replay buffer"
direction).

The parent builds one :class:`DemoReplay` before the workers start (:func:`make_demo_replay`) and hands it to every
worker. A demonstrator worker writes each window's (observation, planner action[, root visits, root values][, action
mask][, safe mask]) pairs (:meth:`DemoReplay.write`; with a per-step ``planner_step`` mask in the window only the
steps the planner decided); every worker, model-free or demonstrator, then adds ``w * L_PI(replay minibatch)`` to
its loss, with the minibatch of ``demo_replay_batch`` pairs drawn uniformly (with replacement) from the filled part
of the buffer and ``w`` = ``demo_replay_coeff``, decayed linearly to 0 over ``demo_replay_anneal_frames`` global
frames when that is > 0 (:func:`replay_weight`). The term uses the same imitation target as the on-line
demonstrations (``algo.imitation_target``).

The buffer is torchrl's: a ``TensorDictReplayBuffer(shared=True)`` (its writes and samples hold one multiprocessing
lock, its write cursor and length are ``mp.Value`` s) over a ``TensorStorage`` whose tensors are allocated in shared
memory by the parent (a lazy storage could not be shared before its first write). Spawned workers receive it pickled
with their spec; several demonstrators may write at once.

Observations are packed exactly (``tests/train/test_demo_replay.py`` checks the round trip on real games): the 15
planes that vary per cell (:mod:`pomrl.features.planes` 0..14) hold multiples of 1 (one-hot planes), 1/10 (bomb
life, bomb blast) or 1/3 (flame life), stored as ``uint8`` codes; the 13 planes from ``time`` on are one value over
the whole board (time k/800, ammo and blast k/10, kick 0/1, empty slots 0), stored as one ``int16`` code each.
Decoding divides the code by the plane's scale in float64 and rounds to float32, which is exactly what the
featurizer computes (``min(x, cap) / scale`` in float64, stored as float32). 28x8x8 float32 planes take 7,168 bytes;
an entry takes 960 + 26 (planes) + 8 (action) bytes, + 6 with ``model.masked_actions``, + 6 with
``model.action_filter: safe`` (the safe mask the demonstrator acted under, which the filtered policy's distribution
needs), + 48 with a soft imitation target (visits and values) = 994 to 1,054 bytes. The danger planes of a
``model.danger_planes`` network (:mod:`pomrl.features.danger`, after the 28) are 0 / 1 per cell: one ``uint8`` per
cell and plane, 64 bytes per plane. A write whose observations do not pack exactly (a change to the features) raises
a ValueError naming the plane.

The buffer is not saved in checkpoints: a resumed run starts with an empty buffer and refills it as the
demonstrators play.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase

from ..features.planes import (
    AMMO_SCALE,
    BLAST_SCALE,
    BOMB_LIFE_SCALE,
    NUM_PLANES,
    P_AGENTS,
    P_BOMB_BLAST,
    P_BOMB_LIFE,
    P_FLAME_LIFE,
    P_TIME,
    PLANE_NAMES,
    TIME_SCALE,
)
from ..models import model_options
from ..objectives import loss_options
from ..sim.constants import NUM_ACTIONS, N

#: the replay options (pomrl/conf/algo/pi_a3c.yaml); demo_replay 0 = no replay (the paper)
REPLAY_DEFAULTS = {
    "demo_replay": 0,
    "demo_replay_batch": 64,
    "demo_replay_coeff": 1.0,
    "demo_replay_anneal_frames": 0,
}
#: the per-step key of a demonstrator window marking the steps the planner decided (demo.trigger); when the
#: window has it (or the imitation loss's mask key), only those steps are written
PLANNER_STEP_KEY = "planner_step"

#: planes 0..CELL_PLANES-1 vary per cell; planes CELL_PLANES.. are constant over the board
CELL_PLANES = P_TIME
#: the flame-life plane holds (life + 1) / 3 (featurize_flat writes 1/3, 2/3, 1)
FLAME_LIFE_SCALE = 3.0


def _scales() -> tuple[torch.Tensor, torch.Tensor]:
    cell = torch.ones(CELL_PLANES, dtype=torch.float64)
    cell[P_BOMB_LIFE], cell[P_BOMB_BLAST], cell[P_FLAME_LIFE] = BOMB_LIFE_SCALE, BLAST_SCALE, FLAME_LIFE_SCALE
    const = torch.ones(NUM_PLANES - CELL_PLANES, dtype=torch.float64)
    const[0] = TIME_SCALE
    for slot in range(4):
        const[P_AGENTS - CELL_PLANES + 3 * slot] = AMMO_SCALE
        const[P_AGENTS - CELL_PLANES + 3 * slot + 1] = BLAST_SCALE
    return cell, const


CELL_SCALES, CONST_SCALES = _scales()


def unpack_observations(cells: torch.Tensor, consts: torch.Tensor) -> torch.Tensor:
    """float32 ``[n, 28, 8, 8]`` planes from their codes (``uint8 [n, 15, 8, 8]``, ``int16 [n, 13]``)."""
    n = cells.shape[0]
    out = torch.empty(n, NUM_PLANES, N, N, dtype=torch.float32)
    out[:, :CELL_PLANES] = (cells.to(torch.float64) / CELL_SCALES.view(-1, 1, 1)).to(torch.float32)
    const = (consts.to(torch.float64) / CONST_SCALES).to(torch.float32)
    out[:, CELL_PLANES:] = const.view(n, -1, 1, 1)
    return out


def pack_observations(obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The exact codes of float32 ``[n, 28, 8, 8]`` planes (see the module docstring); ValueError naming the
    first plane that does not round-trip."""
    if obs.dtype != torch.float32 or tuple(obs.shape[1:]) != (NUM_PLANES, N, N):
        raise ValueError(
            f"demo replay: expected float32 [n, {NUM_PLANES}, {N}, {N}] observations, got {obs.dtype} {list(obs.shape)}"
        )
    x = obs.detach().to(torch.float64)
    cells = (x[:, :CELL_PLANES] * CELL_SCALES.view(-1, 1, 1)).round().clamp(0, 255).to(torch.uint8)
    consts = (x[:, CELL_PLANES:, 0, 0] * CONST_SCALES).round().clamp(-(2**15), 2**15 - 1).to(torch.int16)
    bad = (unpack_observations(cells, consts) != obs).flatten(2).any(-1).any(0)
    if bad.any():
        p = int(bad.nonzero()[0, 0])
        raise ValueError(
            f"demo replay: observation plane {p} ({PLANE_NAMES[p]}) does not pack exactly; the packing in "
            "pomrl/a3c/demo_replay.py must follow pomrl/features/planes.py"
        )
    return cells, consts


def replay_options(algo: Mapping[str, Any] | None) -> dict[str, Any]:
    """The replay options of an algo config (missing ones take :data:`REPLAY_DEFAULTS`), validated (one-line
    ValueError)."""
    opts = {k: (algo or {}).get(k, v) for k, v in REPLAY_DEFAULTS.items()}
    for key, lo in (("demo_replay", 0), ("demo_replay_batch", 1), ("demo_replay_anneal_frames", 0)):
        v = opts[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ValueError(f"algo.{key} must be an integer >= {lo}, got {v!r}")
    c = opts["demo_replay_coeff"]
    if isinstance(c, bool) or not isinstance(c, int | float) or not math.isfinite(c) or c < 0:
        raise ValueError(f"algo.demo_replay_coeff must be a finite number >= 0, got {c!r}")
    return opts


def replay_weight(coeff: float, anneal_frames: int, frames: int) -> float:
    """The replay term's weight at ``frames`` global frames: ``coeff`` when ``anneal_frames`` is 0, else
    ``coeff * max(0, 1 - frames / anneal_frames)``."""
    if anneal_frames <= 0:
        return float(coeff)
    return float(coeff) * max(0.0, 1.0 - frames / anneal_frames)


class DemoReplay:
    """The ring buffer of the last ``size`` demonstrations, shared by all worker processes (module docstring).

    Args: ``size`` (entries), ``batch_size`` (pairs per replay minibatch), ``coeff`` and ``anneal_frames`` (the
    weight schedule, :func:`replay_weight`), ``soft`` (also keep ``mcts_visits`` / ``mcts_values``, for a soft
    imitation target), ``masked`` (also keep ``action_mask``, for a masked policy), ``safe`` (also keep
    ``safe_mask``, for a policy with ``model.action_filter: safe``), ``danger_planes`` (the
    observations carry that many danger planes after the 28, for a ``model.danger_planes`` network).
    """

    def __init__(
        self,
        size: int,
        batch_size: int = 64,
        *,
        coeff: float = 1.0,
        anneal_frames: int = 0,
        soft: bool = False,
        masked: bool = False,
        safe: bool = False,
        danger_planes: int = 0,
    ) -> None:
        from torchrl.data import TensorDictReplayBuffer, TensorStorage
        from torchrl.data.replay_buffers import RandomSampler

        if size < 1 or batch_size < 1:
            raise ValueError(f"demo replay: size and batch_size must be >= 1, got {size}, {batch_size}")
        self.size, self.batch_size = int(size), int(batch_size)
        self.coeff, self.anneal_frames = float(coeff), int(anneal_frames)
        fields = {
            "cells": torch.zeros(size, CELL_PLANES, N, N, dtype=torch.uint8),
            "consts": torch.zeros(size, NUM_PLANES - CELL_PLANES, dtype=torch.int16),
            "expert_action": torch.zeros(size, dtype=torch.int64),
        }
        self.danger_planes = int(danger_planes)
        if self.danger_planes:
            fields["danger"] = torch.zeros(size, self.danger_planes, N, N, dtype=torch.uint8)
        if masked:
            fields["action_mask"] = torch.zeros(size, NUM_ACTIONS, dtype=torch.bool)
        if safe:
            fields["safe_mask"] = torch.zeros(size, NUM_ACTIONS, dtype=torch.bool)
        if soft:
            fields["mcts_visits"] = torch.zeros(size, NUM_ACTIONS, dtype=torch.float32)
            fields["mcts_values"] = torch.zeros(size, NUM_ACTIONS, dtype=torch.float32)
        self.keys = [k for k in fields if k not in ("cells", "consts", "danger")]
        storage = TensorStorage(TensorDict(fields, batch_size=[size]).share_memory_())
        self.buffer = TensorDictReplayBuffer(
            storage=storage, sampler=RandomSampler(), batch_size=self.batch_size, shared=True
        )
        self.buffer.empty()  # a storage built on given tensors starts "full"

    def __len__(self) -> int:
        return len(self.buffer)

    @property
    def fill(self) -> float:
        """The filled fraction of the buffer."""
        return len(self.buffer) / self.size

    def weight(self, frames: int) -> float:
        """The replay term's weight at ``frames`` global frames."""
        return replay_weight(self.coeff, self.anneal_frames, frames)

    def write(self, batch: TensorDictBase, mask_key: Any = None) -> int:
        """Append the pairs of a demonstrator window (any batch shape; rows in ``reshape(-1)`` order), only the
        rows where ``mask_key`` (or :data:`PLANNER_STEP_KEY`) is true when the window has that key. Returns the
        number of pairs written (the last ``size`` rows when a window holds more)."""
        rows = batch.reshape(-1)
        for key in (mask_key, PLANNER_STEP_KEY):
            if key is not None and key in rows.keys():
                rows = rows[rows.get(key).reshape(-1).to(torch.bool)]
                break
        if rows.numel() == 0:
            return 0
        rows = rows[-self.size :]
        obs = rows.get("observation")
        if obs.shape[1] != NUM_PLANES + self.danger_planes:
            raise ValueError(
                f"demo replay: expected {NUM_PLANES} + {self.danger_planes} danger planes, got {obs.shape[1]} planes"
            )
        cells, consts = pack_observations(obs[:, :NUM_PLANES])
        data = {"cells": cells, "consts": consts}
        if self.danger_planes:
            danger = obs[:, NUM_PLANES:]
            if not ((danger == 0) | (danger == 1)).all():
                raise ValueError("demo replay: the danger planes must be 0 / 1 (pomrl.features.danger)")
            data["danger"] = danger.to(torch.uint8)
        for key in self.keys:
            data[key] = rows.get(key)
        self.buffer.extend(TensorDict(data, batch_size=[rows.numel()]))
        return rows.numel()

    def sample(self, batch_size: int | None = None) -> TensorDictBase | None:
        """A minibatch drawn uniformly with replacement from the filled part (``observation`` float32 unpacked,
        ``expert_action`` and the optional keys), or None while the buffer is empty."""
        if len(self.buffer) == 0:
            return None
        s = self.buffer.sample(batch_size or self.batch_size)
        obs = unpack_observations(s.get("cells"), s.get("consts"))
        if self.danger_planes:
            obs = torch.cat([obs, s.get("danger").to(torch.float32)], dim=1)
        out = {"observation": obs}
        for key in self.keys:
            out[key] = s.get(key)
        return TensorDict(out, batch_size=s.batch_size)

    def minibatch(self, frames: int) -> tuple[TensorDictBase | None, float]:
        """What a worker adds at ``frames`` global frames: ``(minibatch, weight)``; the minibatch is None when
        the buffer is empty or the weight has decayed to 0."""
        w = self.weight(frames)
        return (self.sample() if w > 0 else None), w


def make_demo_replay(cfg: Mapping[str, Any]) -> DemoReplay | None:
    """The run's shared buffer from a train config (``algo.demo_replay`` > 0), or None; built in the parent."""
    algo = cfg["algo"]
    opts = replay_options(algo)
    if opts["demo_replay"] == 0:
        return None
    model = model_options(cfg["model"])
    return DemoReplay(
        opts["demo_replay"],
        opts["demo_replay_batch"],
        coeff=float(opts["demo_replay_coeff"]),
        anneal_frames=opts["demo_replay_anneal_frames"],
        soft=loss_options(algo)["imitation_target"] != "action",
        masked=model["masked_actions"],
        safe=model["action_filter"] == "safe",
        danger_planes=model["danger_planes"],
    )
