"""The paper's actor-critic network (appendix of Kartal et al. 2019) as torchrl modules.

Shared trunk: 4 conv layers (32 filters, 3x3, stride 1, padding 1) on the env's ``observation`` planes
``[..., 28, 8, 8]``, then a dense layer of 128 units; two heads on the trunk's ``hidden`` output: a softmax policy
over the 6 actions (``logits`` -> ``action``) and a linear state value (``state_value``). ``torchrl.modules.ConvNet``
squashes any leading batch dims (``[B]``, ``[B, T]``), so the same modules serve acting and the losses. Given an
env's specs, the input planes and the action count come from them (:func:`spec_sizes`), as torchrl's own a2c example
sizes its network from its env; without, from the config (the paper's 28 planes + ``danger_planes``, 6 actions).

Keys: trunk ``observation -> hidden``; policy head ``hidden (+ action_mask) (+ safe_mask) -> logits, action``;
value head ``hidden -> state_value``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import InteractionType, TensorDictModule, TensorDictModuleBase
from tensordict.nn.probabilistic import interaction_type
from torch import nn
from torchrl.data import Categorical as CategoricalSpec
from torchrl.data import Composite
from torchrl.modules import ActorValueOperator, ConvNet, MaskedCategorical, ProbabilisticActor, ValueOperator

NUM_PLANES = 28
BOARD = 8
NUM_ACTIONS = 6

ACTIVATIONS = {"relu": nn.ReLU, "elu": nn.ELU, "tanh": nn.Tanh}

#: the model config keys and their paper values (pomrl/conf/model/paper.yaml)
MODEL_DEFAULTS = {
    "channels": 32,
    "conv_layers": 4,
    "kernel_size": 3,
    "hidden": 128,
    "activation": "relu",
    "masked_actions": False,
    "compute_dtype": "auto",
    "action_filter": "none",
    "safety_net": False,
    "safety_threshold": 0.5,
    "danger_planes": 0,
    "critic": "shared",
    "student_head": False,
    "student_trunk": "shared",
}
COMPUTE_DTYPES = ("auto", "float32", "bfloat16")
#: ``model.critic``: shared (the paper: the value head reads the policy's trunk) | separate (the critic has a trunk
#: of its own, the same layers, reading the observation: no other loss moves its features)
CRITICS = ("shared", "separate")
#: ``model.student_trunk``: shared (the student head reads the policy's ``hidden``, and its term trains that trunk) |
#: separate (the student has a trunk of its own, the same layers, on ``observation``: its term moves only the student,
#: and the acting policy learns exactly as without it)
STUDENT_TRUNKS = ("shared", "separate")
#: ``model.action_filter``: none (paper) | safe (the simulator's safe-action mask, env ``safe_mask``) | learned
#: (the model's own :class:`SafetyNet` predicts that mask; for acting only, e.g. evaluation)
ACTION_FILTERS = ("none", "safe", "learned")
#: the heads a trained network can act with (``eval_head``; pomrl.evaluate's and pomrl.play's ``head``):
#: policy | student (``model.student_head``, :func:`student_as_policy`)
HEADS = ("policy", "student")


#: CPU flags (``/proc/cpuinfo``) of native bf16 arithmetic; without them oneDNN emulates bf16 on AVX512, which
#: is slower than float32 (measured: 1,550 vs 3,800 train frames/s on an AVX512 Xeon without them)
NATIVE_BF16_FLAGS = ("amx_bf16", "avx512_bf16")


def cpu_has_native_bf16(cpuinfo: str | None = None) -> bool:
    """Whether the CPU has native bf16 arithmetic (AMX-BF16 or AVX512-BF16), from ``/proc/cpuinfo``'s flags
    (``cpuinfo``: its text, for tests); False where it cannot be read."""
    if cpuinfo is None:
        try:
            with open("/proc/cpuinfo") as f:
                cpuinfo = f.read()
        except OSError:
            return False
    flags: set[str] = set()
    for line in cpuinfo.splitlines():
        if line.startswith("flags"):
            flags.update(line.split(":", 1)[-1].split())
    return any(f in flags for f in NATIVE_BF16_FLAGS)


def resolve_compute_dtype(name: str) -> torch.dtype:
    """``float32`` | ``bfloat16`` | ``auto`` (bfloat16 where the CPU has native bf16 arithmetic, AMX-BF16 or
    AVX512-BF16, and oneDNN supports it; else float32)."""
    if name == "auto":
        native = cpu_has_native_bf16() and torch.ops.mkldnn._is_mkldnn_bf16_supported()
        return torch.bfloat16 if native else torch.float32
    return {"float32": torch.float32, "bfloat16": torch.bfloat16}[name]


def model_options(cfg: Mapping[str, Any] | None) -> dict[str, Any]:
    """The model options of ``cfg`` (a model config mapping, or None for the paper's), validated."""
    opts = dict(MODEL_DEFAULTS)
    for key, value in (cfg or {}).items():
        if key == "name":
            continue
        if key not in MODEL_DEFAULTS:
            raise ValueError(f"unknown model option {key!r}; expected one of {sorted(MODEL_DEFAULTS)}")
        opts[key] = value
    for key in ("channels", "conv_layers", "kernel_size", "hidden"):
        if not isinstance(opts[key], int) or opts[key] < 1:
            raise ValueError(f"model.{key} must be a positive integer, got {opts[key]!r}")
    if opts["kernel_size"] % 2 != 1:
        raise ValueError(f"model.kernel_size must be odd (same padding), got {opts['kernel_size']}")
    if opts["activation"] not in ACTIVATIONS:
        raise ValueError(f"unknown model.activation {opts['activation']!r}; expected one of {sorted(ACTIVATIONS)}")
    opts["masked_actions"] = bool(opts["masked_actions"])
    if opts["compute_dtype"] not in COMPUTE_DTYPES:
        raise ValueError(f"model.compute_dtype must be one of {list(COMPUTE_DTYPES)}, got {opts['compute_dtype']!r}")
    if opts["action_filter"] not in ACTION_FILTERS:
        raise ValueError(f"model.action_filter must be one of {list(ACTION_FILTERS)}, got {opts['action_filter']!r}")
    opts["safety_net"] = bool(opts["safety_net"])
    if not isinstance(opts["student_head"], bool):
        raise ValueError(f"model.student_head must be true | false, got {opts['student_head']!r}")
    if opts["action_filter"] == "learned" and not opts["safety_net"]:
        raise ValueError("model.action_filter=learned needs a model with model.safety_net=true")
    from ..features.danger import DANGER_PLANES_MAX

    k = opts["danger_planes"]
    if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k <= DANGER_PLANES_MAX:
        raise ValueError(f"model.danger_planes must be an integer in 0..{DANGER_PLANES_MAX}, got {k!r}")
    if opts["critic"] not in CRITICS:
        raise ValueError(f"model.critic must be one of {list(CRITICS)}, got {opts['critic']!r}")
    if opts["student_trunk"] not in STUDENT_TRUNKS:
        raise ValueError(f"model.student_trunk must be one of {list(STUDENT_TRUNKS)}, got {opts['student_trunk']!r}")
    if opts["student_trunk"] == "separate" and not opts["student_head"]:
        raise ValueError("model.student_trunk=separate is the student's trunk: it needs model.student_head=true")
    t = opts["safety_threshold"]
    if isinstance(t, bool) or not isinstance(t, int | float) or not 0.0 < t < 1.0:
        raise ValueError(f"model.safety_threshold must be a number in (0, 1), got {t!r}")
    return opts


def input_planes(cfg: Mapping[str, Any] | None) -> int:
    """The number of observation planes the network ``cfg`` reads: the paper's 28, plus ``model.danger_planes``
    (:mod:`pomrl.features.danger`, appended after them)."""
    return NUM_PLANES + model_options(cfg)["danger_planes"]


def spec_sizes(cfg: Mapping[str, Any] | None, observation_spec: Any = None, action_spec: Any = None) -> tuple[int, int]:
    """The network's ``(input planes, actions)``: from an env's specs where given, else the config's
    (:func:`input_planes`, :data:`NUM_ACTIONS`).

    ``observation_spec``: the env's ``observation_spec`` (a ``Composite``; its ``observation`` entry is read) or that
    entry itself, laid out channels first ``[..., C, H, W]`` (``MiniPommermanEnv``: ``[B, 28, 8, 8]``); its ``C``
    must be the planes the config reads (28 + ``model.danger_planes``) and ``H, W`` the 8 x 8 board. ``action_spec``:
    a discrete spec (``Categorical`` / ``OneHot``, or a ``Composite`` with an ``action`` entry); its ``space.n`` is
    the action count. A spec that does not fit raises ValueError."""
    planes, actions = input_planes(cfg), NUM_ACTIONS
    if observation_spec is not None:
        if isinstance(observation_spec, Composite):
            observation_spec = observation_spec["observation"]
        shape = tuple(observation_spec.shape)
        if len(shape) < 3:
            raise ValueError(f"the observation spec must be [..., planes, {BOARD}, {BOARD}], got shape {list(shape)}")
        if shape[-3] != planes:
            k = planes - NUM_PLANES
            raise ValueError(
                f"the observation spec has {shape[-3]} planes but the model config reads {planes} "
                f"({NUM_PLANES} + model.danger_planes={k})"
            )
        if shape[-2:] != (BOARD, BOARD):
            raise ValueError(f"the observation spec's board is {list(shape[-2:])}, the network's is [{BOARD}, {BOARD}]")
    if action_spec is not None:
        if isinstance(action_spec, Composite):
            action_spec = action_spec["action"]
        n = getattr(getattr(action_spec, "space", None), "n", None)
        if not isinstance(n, int) or n < 1:
            raise ValueError(
                f"the action spec must be discrete (Categorical / OneHot), got {type(action_spec).__name__}"
            )
        actions = n
    return planes, actions


class SafetyNet(nn.Module):
    """A small network of its own (no parameter shared with the actor-critic) that predicts, from the
    ``observation`` planes, which actions the simulator's safe-action filter allows: ``safety_logits`` ``[..., 6]``,
    ``sigmoid`` = P(action safe). Trained by binary cross-entropy on the env's ``safe_mask``
    (``algo.safety_net_coeff``); with ``model.action_filter: learned`` the policy acts within the actions it calls
    safe (:func:`learned_safe_mask`), so a trained agent needs no simulator filter. 2 conv layers x 16 filters
    (3x3) and a dense layer of 128 units (a global view: the filter's reasoning spans blast lines and escapes).
    ``planes`` / ``actions``: the input planes and the action count (:func:`spec_sizes`)."""

    def __init__(self, channels: int = 16, hidden: int = 128, planes: int = NUM_PLANES, actions: int = NUM_ACTIONS):
        super().__init__()
        self.layers = nn.Sequential(
            nn.Conv2d(planes, channels, 3, padding=1),
            nn.ReLU(),
            nn.Conv2d(channels, channels, 3, padding=1),
            nn.ReLU(),
            nn.Flatten(),
            nn.Linear(channels * BOARD * BOARD, hidden),
            nn.ReLU(),
            nn.Linear(hidden, actions),
        )
        self.actions = actions

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        lead = observation.shape[:-3]
        out = self.layers(observation.reshape(-1, *observation.shape[-3:]))
        return out.reshape(*lead, self.actions)


def learned_safe_mask(safety_logits: torch.Tensor, threshold: float = 0.5) -> torch.Tensor:
    """The actions a :class:`SafetyNet` calls safe: ``sigmoid(logits) >= threshold``; a row where it calls none
    safe keeps its most likely safe action (never empty)."""
    p = torch.sigmoid(safety_logits)
    mask = p >= threshold
    best = torch.nn.functional.one_hot(p.argmax(-1), p.shape[-1]).to(torch.bool)
    return torch.where(mask.any(-1, keepdim=True), mask, best)


def policy_mask(safe_mask: torch.Tensor, action_mask: torch.Tensor | None = None) -> torch.Tensor:
    """The actions the filtered policy may take: ``safe_mask & action_mask`` (``safe_mask`` alone without an
    ``action_mask``); a row where the two share no action keeps ``safe_mask`` (the filter's guarantee wins). Both
    masks always hold an action (Stop is never masked by ``action_mask``; ``safe_mask`` is never empty), and a safe
    action that ``action_mask`` calls pointless (a move into a wall) has the same outcome as Stop, so the fallback
    is a guard that real states do not reach."""
    if action_mask is None:
        return safe_mask
    both = safe_mask & action_mask
    return torch.where(both.any(-1, keepdim=True), both, safe_mask)


class SafeMaskedCategorical(MaskedCategorical):
    """torchrl's ``MaskedCategorical`` on :func:`policy_mask` of two masks (``mask`` = the env's ``safe_mask``,
    ``action_mask`` = the env's ``action_mask``): ``MaskedCategorical`` takes a single mask, and the two options
    (``model.action_filter: safe``, ``model.masked_actions``) are independent, so this merges them."""

    def __init__(self, logits: torch.Tensor, mask: torch.Tensor, action_mask: torch.Tensor | None = None) -> None:
        super().__init__(logits=logits, mask=policy_mask(mask, action_mask))


class ChannelsLast(nn.Module):
    """Identity on values; lays ``[..., C, H, W]`` out channels-last (oneDNN's fast conv layout on CPU)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x.movedim(-3, -1).contiguous().movedim(-1, -3)


class Trunk(nn.Module):
    """The shared trunk, run under CPU autocast when ``dtype`` is bfloat16 (parameters and gradients stay
    float32; the output ``hidden`` is cast back to float32, so the heads, the distributions and the losses run in
    float32)."""

    def __init__(self, layers: nn.Sequential, dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.layers = layers
        self.dtype = dtype

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.dtype == torch.float32:
            return self.layers(x)
        with torch.autocast("cpu", dtype=self.dtype):
            y = self.layers(x)
        return y.float()


def make_trunk(opts: Mapping[str, Any], planes: int) -> Trunk:
    """The paper's trunk for the options ``opts`` (:func:`model_options`) on ``planes`` input planes: ``conv_layers``
    convolutions of ``channels`` filters, then a dense layer of ``hidden`` units (observation -> hidden)."""
    act = ACTIVATIONS[opts["activation"]]
    conv = ConvNet(
        in_features=planes,
        num_cells=[opts["channels"]] * opts["conv_layers"],
        kernel_sizes=opts["kernel_size"],
        strides=1,
        paddings=opts["kernel_size"] // 2,
        activation_class=act,
    )
    layers = nn.Sequential(ChannelsLast(), conv, nn.Linear(opts["channels"] * BOARD * BOARD, opts["hidden"]), act())
    return Trunk(layers, resolve_compute_dtype(opts["compute_dtype"]))


def make_actor_critic(
    cfg: Mapping[str, Any] | None = None, *, observation_spec: Any = None, action_spec: Any = None
) -> ActorValueOperator:
    """Build the paper's network as an ``ActorValueOperator`` (shared trunk, policy head, value head).

    ``cfg`` holds the model options (``pomrl/conf/model/paper.yaml``: channels, conv_layers, kernel_size, hidden,
    activation, masked_actions); None gives the paper's network. The policy samples by default
    (``InteractionType.RANDOM``); under ``set_exploration_type(ExplorationType.DETERMINISTIC)`` it acts greedily.
    With ``masked_actions`` the policy is a ``MaskedCategorical`` reading the env's ``action_mask``; with
    ``action_filter: safe`` it reads the env's ``safe_mask`` too (:class:`SafeMaskedCategorical`, the actions
    :func:`pomrl.agents.safe_random.safe_action_mask` does not prove fatal, combined with ``action_mask`` when
    ``masked_actions`` is on).
    ``safety_net: true`` adds ``model.safety_net`` (:class:`SafetyNet`, its own parameters, ``observation ->
    safety_logits``); ``student_head: true`` adds ``model.student_head`` (a linear layer ``hidden ->
    student_logits``, trained by ``algo.student_coeff``'s term, played by :func:`student_as_policy`; with
    ``student_trunk: separate`` a trunk of its own and that layer, ``observation -> student_logits``);
    ``action_filter: learned`` builds the unfiltered policy head, and the acting paths
    (:class:`pomrl.checkpoint.CheckpointPolicy`) mask it with :func:`learned_safe_mask`.
    ``compute_dtype`` (``auto`` | ``float32`` | ``bfloat16``) is the trunk's autocast type (:class:`Trunk`); the
    parameters are float32 either way, so checkpoints move freely between the two.
    ``critic: separate`` gives the value head a trunk of its own (the same layers, on ``observation``), so the
    critic's features are its own (the policy, imitation and safety terms never reach them, and the critic's loss
    never reaches the policy's trunk); the paper's is ``shared``. Acting runs only the policy's trunk either way.
    ``observation_spec`` / ``action_spec``: an env's specs (``env.observation_spec``, ``env.action_spec``), which
    size the input planes and the action count (policy head, safety net, the actor's spec) where given
    (:func:`spec_sizes`; a spec that disagrees with ``cfg``, e.g. its ``danger_planes``, raises ValueError); without
    them the config's sizes (28 + ``danger_planes`` planes, 6 actions), as checkpoint loading builds the network.

    Use ``.get_policy_operator()`` / ``.get_value_operator()`` for the full actor / critic and
    ``.get_policy_head()`` / ``.get_value_head()`` for the heads that read ``hidden`` (with ``critic: separate``
    the value head reads ``observation``).
    """
    opts = model_options(cfg)
    planes, actions = spec_sizes(opts, observation_spec, action_spec)
    trunk = make_trunk(opts, planes)
    common = TensorDictModule(trunk, in_keys=["observation"], out_keys=["hidden"])
    logits = TensorDictModule(nn.Linear(opts["hidden"], actions), in_keys=["hidden"], out_keys=["logits"])
    if opts["action_filter"] == "safe":
        dist_keys: Any = {"logits": "logits", "mask": "safe_mask"}
        if opts["masked_actions"]:
            dist_keys["action_mask"] = "action_mask"
        dist_class: Any = SafeMaskedCategorical
    elif opts["masked_actions"]:
        dist_keys, dist_class = {"logits": "logits", "mask": "action_mask"}, MaskedCategorical
    else:
        dist_keys, dist_class = ["logits"], torch.distributions.Categorical
    policy_head = ProbabilisticActor(
        logits,
        in_keys=dist_keys,
        out_keys=["action"],
        spec=CategoricalSpec(actions),
        distribution_class=dist_class,
        default_interaction_type=InteractionType.RANDOM,
        return_log_prob=False,
    )
    if opts["critic"] == "separate":  # its own trunk on the observation; the policy's losses never reach it
        critic = nn.Sequential(make_trunk(opts, planes), nn.Linear(opts["hidden"], 1))
        value_head = ValueOperator(critic, in_keys=["observation"])
    else:
        value_head = ValueOperator(nn.Linear(opts["hidden"], 1), in_keys=["hidden"])
    model = ActorValueOperator(common, policy_head, value_head)
    if opts["safety_net"]:  # a submodule of its own: in parameters() and state_dict(), never in the forward
        net = SafetyNet(planes=planes, actions=actions)
        model.safety_net = TensorDictModule(net, in_keys=["observation"], out_keys=["safety_logits"])
        model.safety_net.threshold = float(opts["safety_threshold"])
    if opts["student_head"]:  # a second policy head, moved by algo.student_coeff's term only
        if opts["student_trunk"] == "separate":  # its own trunk on the observation; the teacher's never moves for it
            net = nn.Sequential(make_trunk(opts, planes), nn.Linear(opts["hidden"], actions))
            model.student_head = TensorDictModule(net, in_keys=["observation"], out_keys=["student_logits"])
        else:  # on the shared hidden
            head = nn.Linear(opts["hidden"], actions)
            model.student_head = TensorDictModule(head, in_keys=["hidden"], out_keys=["student_logits"])
    return model


#: the state-dict prefixes of the policy head's logits layer and of the student head (:func:`student_as_policy`)
POLICY_LOGITS_KEY, STUDENT_HEAD_KEY = "module.1.module.0.module.", "student_head.module."
#: the prefixes of the trunk, of a shared critic's value layer and of a separate critic's trunk and value layer
TRUNK_KEY, SHARED_VALUE_KEY = "module.0.module.layers.", "module.2.module."
CRITIC_TRUNK_KEY, CRITIC_VALUE_KEY = "module.2.module.0.layers.", "module.2.module.1."


def student_as_policy(
    state_dict: Mapping[str, torch.Tensor], model_cfg: Mapping[str, Any]
) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """The network that acts with a ``model.student_head: true`` model's student head: its weights (the trunk and
    value head as they are, the student head's layer in the policy head's place, the student head dropped) and
    its model config (``student_head: false``, ``action_filter: none``: the student learned to act without the
    filter). A plain :func:`make_actor_critic` network of that config loads them, so every acting path
    (evaluation, the viewer, shipping) plays the student. ValueError for a network without a student head.

    With ``student_trunk: separate`` the student's trunk takes the trunk's place too, and the critic keeps its own
    features: a shared critic becomes a ``critic: separate`` one (the teacher's trunk and value layer), so the
    exported network's value is the run's value, and a fine-tune from it starts with the run's critic."""
    opts = model_options(model_cfg)
    if not opts["student_head"]:
        raise ValueError("head=student needs a network trained with model.student_head=true")
    plain = {**model_cfg, "student_head": False, "student_trunk": "shared", "action_filter": "none"}
    if opts["student_trunk"] == "shared":
        out = {k: v for k, v in state_dict.items() if not k.startswith(STUDENT_HEAD_KEY)}
        for name in ("weight", "bias"):
            out[POLICY_LOGITS_KEY + name] = state_dict[STUDENT_HEAD_KEY + name]
        return out, plain
    # old prefix -> new prefix: the student's trunk and logits layer take the trunk's and the policy head's places;
    # a shared critic's features (the teacher's trunk) and value layer become a separate critic's
    moves = {STUDENT_HEAD_KEY + "0.layers.": TRUNK_KEY, STUDENT_HEAD_KEY + "1.": POLICY_LOGITS_KEY}
    if opts["critic"] == "shared":
        moves |= {TRUNK_KEY: CRITIC_TRUNK_KEY, SHARED_VALUE_KEY: CRITIC_VALUE_KEY}
    out = {}
    for key, value in state_dict.items():
        old = next((p for p in moves if key.startswith(p)), None)
        if old is not None:
            out[moves[old] + key.removeprefix(old)] = value
        elif not key.startswith((TRUNK_KEY, POLICY_LOGITS_KEY)):  # a separate critic, the safety net: as they are
            out[key] = value
    return out, {**plain, "critic": "separate"}


class ActingPolicy(TensorDictModuleBase):
    """The acting path of a :func:`make_actor_critic` policy: the same trunk and head modules (same parameters),
    called on plain tensors, writing only ``action``.

    Equivalent to ``model.get_policy_operator()`` for acting (samples from the softmax; greedy under
    ``set_exploration_type(DETERMINISTIC)`` or ``MODE``), minus the TensorDict bookkeeping of the intermediate
    ``hidden`` / ``logits`` entries, which costs about as much as the network's forward at 16 games per worker
    (measured in docs/training.md). ``masked`` / ``safe``: the model's ``masked_actions`` / ``action_filter ==
    "safe"`` (the same masks as the distribution, :func:`policy_mask`). ``leak`` (``algo.filter_leak``, set by the
    worker before each window): on that share of the steps (drawn per game) the safe-action filter is open, and
    the step's ``safe_mask`` is overwritten with all-true, so the loss sees the distribution the step acted with.

    ``keep_graph`` (``algo.reuse_acting_graph``): the trunk runs with grad enabled (even under ``torch.no_grad``)
    and each call's ``hidden`` is kept with its autograd graph; :meth:`take_hidden` returns the kept steps
    stacked ``[B, T, hidden]`` (time last, as :func:`pomrl.a3c.worker.collect_window` and torchrl's ``Collector``
    stack the window) for the loss, which then skips its own trunk pass. The policy head still runs without grad
    on the detached ``hidden`` (same values), so the sampled actions and the RNG use are those of
    ``keep_graph=False``.
    """

    def __init__(
        self, model: ActorValueOperator, masked: bool = False, safe: bool = False, keep_graph: bool = False
    ) -> None:
        super().__init__()
        self.trunk = model.module[0].module
        self.head = model.get_policy_head().module[0].module
        self.masked, self.safe = masked, safe
        self.leak = 0.0  # algo.filter_leak: the share of steps on which the safe-action filter is open (set per window)
        self.keep_graph = keep_graph
        self.kept: list[torch.Tensor] = []  # keep_graph: each call's hidden, with its graph, until take_hidden()
        self.in_keys = ["observation"] + (["action_mask"] if masked else []) + (["safe_mask"] if safe else [])
        self.out_keys = ["action"]

    def take_hidden(self) -> torch.Tensor:
        """The ``hidden`` of the calls since the last take (``keep_graph``), stacked ``[B, T, hidden]`` with their
        graphs; clears them. ValueError when there are none."""
        if not self.kept:
            raise ValueError("ActingPolicy.take_hidden: no kept hidden (keep_graph=False, or no step since the last)")
        hidden, self.kept = torch.stack(self.kept, dim=-2), []
        return hidden

    def drop_hidden(self) -> None:
        """Forget the kept ``hidden`` of the calls so far: those of calls that are not steps of a window (torchrl's
        ``Collector`` calls its policy once when it is built, to read its outputs)."""
        self.kept = []

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        obs = td.get("observation")
        if self.keep_graph:
            with torch.enable_grad():
                hidden = self.trunk(obs)
            self.kept.append(hidden)
            with torch.no_grad():
                logits = self.head(hidden.detach())
        else:
            logits = self.head(self.trunk(obs))
        if self.safe:
            safe = td.get("safe_mask")
            if self.leak > 0:  # open the filter on a random share of the steps; the batch keeps the mask acted on
                safe = safe | (torch.rand(safe.shape[:-1]) < self.leak).unsqueeze(-1)
                td.set("safe_mask", safe)
            mask = policy_mask(safe, td.get("action_mask") if self.masked else None)
            logits = logits.masked_fill(~mask, float("-inf"))
        elif self.masked:
            logits = logits.masked_fill(~td.get("action_mask"), float("-inf"))
        if interaction_type() in (InteractionType.DETERMINISTIC, InteractionType.MODE):
            action = logits.argmax(-1)
        else:
            flat = torch.softmax(logits.reshape(-1, logits.shape[-1]), -1)
            action = torch.multinomial(flat, 1).reshape(logits.shape[:-1])
        td.set("action", action)
        return td


def num_parameters(model: nn.Module) -> int:
    """The number of scalar parameters of ``model``."""
    return sum(p.numel() for p in model.parameters())
