"""Training checkpoints: atomic save, validated load, and :func:`load_policy` for evaluation and play.

A checkpoint is a ``torch.save`` of a plain dict (loadable with ``weights_only=True``)::

    format "pomrl-a3c", version 1, kind "train" (absent in older files: "train"), model (state dict),
    optimizer (SharedAdam state dict), counters {frames, episodes, updates, wall_s, segment, metrics...},
    config (the resolved train config), rng {torch (the parent's torch RNG state), seed, segment}

A shipped model (``python -m pomrl.ship``, ``models/<name>.pt``) is the same format with kind "model": model,
counters and config only (no optimiser state, no RNG), so it is small; :func:`load_policy` reads both kinds,
a resume needs kind "train".

Workers' random streams are derived from ``(seed, segment)`` (``numpy.random.SeedSequence``); a resumed run
starts the next segment, so its streams are fresh and reproducible from the checkpoint, not a replay of the
streams the interrupted workers were in the middle of (Hogwild updates are not reproducible anyway).
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

FORMAT = "pomrl-a3c"
VERSION = 1
LAST = "last.pt"
FINAL = "final.pt"
BEST = "best.pt"  # the periodic evaluation's best weights (``eval_select``), a kind "model" checkpoint
#: the counters that say when a checkpoint (or an evaluation of it) was made
RUN_COUNTERS = ("frames", "episodes", "updates", "wall_s")
#: the checkpoint kinds and the keys each must hold
KINDS = {"train": ("model", "optimizer", "counters", "config"), "model": ("model", "counters", "config")}


def save_checkpoint(path: str | os.PathLike, payload: Mapping[str, Any]) -> Path:
    """Write ``payload`` (plus format and version) to ``path`` atomically: a temp file in the same directory,
    flushed and fsynced, then ``os.replace``; a reader never sees a partial file."""
    path = Path(path)
    data = {"format": FORMAT, "version": VERSION, **payload}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as f:
            torch.save(data, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
    return path


def load_checkpoint(path: str | os.PathLike, kinds: tuple[str, ...] = ("train",)) -> dict[str, Any]:
    """Load and check a checkpoint of one of ``kinds`` (``train``: a training checkpoint, ``model``: a shipped
    model, see the module docstring); ValueError (one line, naming the file) if it is missing, truncated,
    corrupt, not a pomrl checkpoint or of another kind."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"checkpoint {path}: no such file")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated zip, foreign pickle, random bytes ...
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(f"checkpoint {path}: unreadable (truncated or not a torch file): {msg}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"checkpoint {path}: not a pomrl training checkpoint (format {FORMAT!r} expected)")
    if data.get("version") != VERSION:
        raise ValueError(f"checkpoint {path}: version {data.get('version')!r}, this code reads version {VERSION}")
    kind = data.get("kind", "train")
    if kind not in KINDS:
        raise ValueError(f"checkpoint {path}: unknown kind {kind!r}; expected one of {sorted(KINDS)}")
    if kind not in kinds:
        what = "a shipped model (no optimiser state)" if kind == "model" else f"a {kind!r} checkpoint"
        raise ValueError(f"checkpoint {path}: {what}, not a {' or '.join(kinds)} checkpoint")
    for key in KINDS[kind]:
        if key not in data:
            raise ValueError(f"checkpoint {path}: missing {key!r}")
    return data


def find_checkpoint(path: str | os.PathLike) -> Path:
    """``path`` itself if it is a file; for a run directory its ``final.pt`` (written at a clean end) if
    present, else its ``last.pt``. ValueError (one line) when there is no such file or directory, or the
    directory holds neither."""
    path = Path(path)
    if path.is_file():
        return path
    if path.is_dir():
        for name in (FINAL, LAST):
            if (path / name).is_file():
                return path / name
        raise ValueError(f"checkpoint {path}: a directory with neither {FINAL} nor {LAST}")
    raise ValueError(f"checkpoint {path}: no such file or run directory")


def check_temperature(temperature: object) -> float:
    """``temperature`` as a float; ValueError (one line) unless it is a finite number > 0."""
    try:
        t = float(temperature)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        t = math.nan
    if isinstance(temperature, bool) or not math.isfinite(t) or t <= 0:
        raise ValueError(f"temperature must be a finite number > 0, got {temperature!r}")
    return t


class CheckpointPolicy:
    """A trained policy as an agent: ``policy(states [B, S] int16, seats [B] or int) -> actions [B] int64``.

    Keeps, per game slot ``b``, the previous state and the feature tracker that the 28 planes need (the enemy's
    ammo, blast strength and kick are learned from what is seen between consecutive states). A slot whose state
    is a game start (``step_count == 0``) or does not follow its previous state by exactly one step starts a new
    tracker, so a caller needs no reset call; :meth:`reset` forces it. Row ``i`` of a call is slot ``i`` unless
    ``slots`` names the slots of the rows (a batched evaluation passes only its games still running).
    ``greedy=True`` takes the most likely action, else actions are sampled with the policy's own seeded
    generator. ``temperature`` (> 0; 1 = the trained policy) divides the logits before the softmax, so a sampled
    policy draws from ``softmax(logits / temperature)``: below 1 sharper, toward the greedy one (which it leaves
    unchanged). ``masked`` / ``safe``: the network's ``model.masked_actions`` / ``model.action_filter == "safe"``
    inputs, computed here from the state (the safe-action mask of :mod:`pomrl.agents.safe_random`);
    ``learned_threshold``: the network's ``model.action_filter == "learned"`` (the policy acts within the actions
    its own ``safety_net`` calls safe, :func:`pomrl.models.actor_critic.learned_safe_mask`); ``danger_planes``:
    the network's ``model.danger_planes`` (:mod:`pomrl.features.danger`, appended to the 28 planes). The forward
    pass runs with
    ``threads`` torch threads (1 by default: at a few games per call extra threads only contend; measured
    1.1 ms vs 35 ms per B=1 call with 2 threads on a busy 2-core machine).
    """

    def __init__(
        self,
        model: torch.nn.Module,
        greedy: bool = True,
        seed: int = 0,
        masked: bool = False,
        threads: int = 1,
        safe: bool = False,
        learned_threshold: float | None = None,
        danger_planes: int = 0,
        temperature: float = 1.0,
    ) -> None:
        self.model = model.eval()
        self.temperature = check_temperature(temperature)
        self.danger_planes = int(danger_planes)
        self.safe = safe
        self.learned = learned_threshold  # None, or the threshold of the model's SafetyNet filter
        self.threads = threads
        self.policy = model.get_policy_operator()
        self.greedy = greedy
        self.masked = masked
        self.generator = torch.Generator().manual_seed(seed)
        self.prev: np.ndarray | None = None
        self.trackers: np.ndarray | None = None

    def reset(self) -> None:
        """Forget every slot's history."""
        self.prev = self.trackers = None

    def __call__(self, states: np.ndarray, seats) -> np.ndarray:
        """The actions (int64 [B]) for the games ``states`` [B, S] played from ``seats`` (int or [B])."""
        probs = self.probs(states, seats)
        if self.greedy:
            return probs.argmax(-1).numpy().astype(np.int64)
        return torch.multinomial(probs, 1, generator=self.generator).squeeze(-1).numpy().astype(np.int64)

    @torch.no_grad()
    def probs(self, states: np.ndarray, seats, slots: np.ndarray | None = None) -> torch.Tensor:
        """The policy's action probabilities (float32 [B, 6]); advances the per-slot trackers.

        ``slots`` (int [B], distinct): the slot of each row; None means rows ``0..B-1``, and a call with another
        B than the previous one forgets every slot. With ``slots`` the slots are kept across calls of any size.
        """
        from tensordict import TensorDict

        from .features import (
            action_mask_batch,
            featurize_batch,
            new_planes,
            new_trackers,
            reset_tracker_batch,
            update_tracker_batch,
        )
        from .sim.constants import OFF_STEP

        states = np.ascontiguousarray(states, dtype=np.int16)
        if states.ndim != 2:
            raise ValueError(f"states: expected [B, STATE_SIZE] int16, got shape {states.shape}")
        n = states.shape[0]
        seats = np.ascontiguousarray(np.broadcast_to(np.asarray(seats, dtype=np.int64), (n,)))
        if slots is None:
            if self.prev is None or self.prev.shape[0] != n:
                self.prev, self.trackers = states.copy(), new_trackers(n)
            rows = slice(None)
        else:
            rows = np.asarray(slots, dtype=np.int64)
            size = int(rows.max()) + 1 if n else 0
            if self.prev is None or self.prev.shape[0] < size:  # new slots: their state is taken as fresh below
                old = 0 if self.prev is None else self.prev.shape[0]
                grow = np.zeros((size - old, states.shape[1]), dtype=np.int16)
                self.prev = grow if self.prev is None else np.concatenate([self.prev, grow])
                grown = new_trackers(size - old)
                self.trackers = grown if self.trackers is None else np.concatenate([self.trackers, grown])
        prev, trackers = self.prev[rows].copy(), self.trackers[rows].copy()
        fresh = (states[:, OFF_STEP] == 0) | (states[:, OFF_STEP] != prev[:, OFF_STEP] + 1)
        reset_tracker_batch(trackers, fresh)
        prev[fresh] = states[fresh]
        update_tracker_batch(trackers, prev, states, seats)  # a fresh slot: prev == state, no-op
        self.prev[rows] = states
        self.trackers[rows] = trackers
        planes = new_planes(n)
        featurize_batch(states, trackers, seats, planes)
        if self.danger_planes:
            from .features.danger import with_danger_planes

            planes = with_danger_planes(planes, states, self.danger_planes)
        data = {"observation": torch.from_numpy(planes)}
        if self.masked:
            mask = np.zeros((n, 6), dtype=np.bool_)
            action_mask_batch(states, seats, mask)
            data["action_mask"] = torch.from_numpy(mask)
        if self.safe:
            from .agents.memory import MEMORY_SIZE
            from .agents.safe_random import safe_action_mask_batch

            safe = np.zeros((n, 6), dtype=np.bool_)
            safe_action_mask_batch(states, seats, np.zeros(MEMORY_SIZE, dtype=np.int16), safe)
            data["safe_mask"] = torch.from_numpy(safe)
        threads = torch.get_num_threads()
        torch.set_num_threads(self.threads)  # small batches are latency-bound: more threads only contend
        try:
            td = TensorDict(data, batch_size=[n])
            logits = self.policy.get_dist(td).logits
            if self.learned is not None:
                from .models.actor_critic import learned_safe_mask

                allowed = learned_safe_mask(self.model.safety_net(td).get("safety_logits"), self.learned)
                logits = logits.masked_fill(~allowed, float("-inf"))
        finally:
            torch.set_num_threads(threads)
        return torch.softmax(logits if self.temperature == 1.0 else logits / self.temperature, -1)


def load_policy(
    ckpt_path: str | os.PathLike,
    greedy: bool = True,
    seed: int = 0,
    action_filter: str | None = None,
    head: str = "policy",
    temperature: float = 1.0,
) -> CheckpointPolicy:
    """The policy stored in a training checkpoint or a shipped model (a file, or a run directory: its
    ``final.pt`` if present, else its ``last.pt``; :func:`find_checkpoint`).

    Returns a :class:`CheckpointPolicy`: ``policy(states, seats) -> actions`` (numpy), with features and the
    opponent tracker handled inside (new games are detected from the states' step counts). ``action_filter``
    (``none`` | ``safe`` | ``learned``) overrides the network's own ``model.action_filter`` (None keeps it), e.g.
    to play a policy trained with the safe-action filter without it, or within its own learned filter.
    ``head="student"`` plays the network's student head (``model.student_head``) instead, with no filter
    (:func:`pomrl.models.actor_critic.student_as_policy`; ValueError for a network without one). ``temperature``:
    :class:`CheckpointPolicy`'s (checked before any file is read).
    """
    from .models.actor_critic import HEADS, student_as_policy

    if head not in HEADS:
        raise ValueError(f"head must be {' | '.join(HEADS)}, got {head!r}")
    check_temperature(temperature)
    data = load_checkpoint(find_checkpoint(ckpt_path), kinds=tuple(KINDS))
    model_cfg = dict(data["config"].get("model", {}))
    if action_filter is not None:
        model_cfg["action_filter"] = action_filter
    weights = data["model"]
    if head == "student":
        weights, model_cfg = student_as_policy(weights, model_cfg)
    return policy_from_weights(weights, model_cfg, greedy=greedy, seed=seed, temperature=temperature)


def policy_from_weights(
    state_dict: Mapping[str, torch.Tensor],
    model_cfg: Mapping[str, Any],
    greedy: bool = True,
    seed: int = 0,
    temperature: float = 1.0,
) -> CheckpointPolicy:
    """A :class:`CheckpointPolicy` on a fresh copy of the network ``model_cfg`` holding ``state_dict`` (a copy:
    the training run's shared weights may move on while it plays)."""
    from .models import make_actor_critic

    model = make_actor_critic(model_cfg)
    model.load_state_dict(state_dict)
    return CheckpointPolicy(
        model,
        greedy=greedy,
        seed=seed,
        masked=bool(model_cfg.get("masked_actions", False)),
        safe=model_cfg.get("action_filter", "none") == "safe",
        learned_threshold=float(model_cfg.get("safety_threshold", 0.5))
        if model_cfg.get("action_filter") == "learned"
        else None,
        danger_planes=int(model_cfg.get("danger_planes", 0) or 0),
        temperature=temperature,
    )
