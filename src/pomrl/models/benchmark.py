"""The network's own cost and this CPU's ceiling for it: ``python -m pomrl.bench --only net``.

Issue 13 asks for 20,000 A3C frames/s on 2 cores. Each learner frame costs one acting forward of the paper
network and, in its window's update, one backward (the loss reuses the acting pass's trunk graph,
``algo.reuse_acting_graph``). These figures say how far the network alone lets a worker go on this machine,
whatever the env, the loss arithmetic and the optimiser cost (one thread, float32, the default shape of
``env.num_envs`` 32 games x ``algo.t_max`` 10 steps):

- ``net_train_mflop_per_frame``: the network's matmul and convolution FLOPs per learner frame (acting forward +
  backward of the window), counted by ``torch.utils.flop_counter.FlopCounterMode`` on the real modules (the
  elementwise ops, the softmax and autograd's bookkeeping are not counted).
- ``net_train_us_per_frame``: measured time of that work per frame: 10 trunk forwards of 32 games with their
  graphs kept, both heads once on the stacked ``[32, 10, hidden]``, an A3C-shaped loss on the 320 frames, one
  backward (median of repeats).
- ``net_act_us_per_frame``: one trunk forward without a graph per frame (the heads are not timed).
- ``net_train_gflops``: the first over the second, what the network work achieves.
- ``cpu_matmul_gflops``: a 1024 x 1024 float32 matmul on one thread, this CPU's attainable peak for dense math.
- ``train_frames_per_s_net_bound``: ``2e6 / net_train_us_per_frame``, the frames/s of 2 workers if the network
  were their only cost; ``train_frames_per_s_peak_bound``: the same if the network ran at the matmul peak.
- ``net_train_us_per_frame_auto`` and ``train_frames_per_s_net_bound_auto``: the same work in the trunk's
  arithmetic that training uses by default (``model.compute_dtype: auto``: bfloat16 autocast on a CPU with native
  bf16, AVX512-BF16 or AMX; float32 elsewhere, where the two figures repeat the float32 ones); the reference
  column names the dtype.
"""

from __future__ import annotations

import time

import torch
from torch.utils.flop_counter import FlopCounterMode

from .actor_critic import BOARD, make_actor_critic, resolve_compute_dtype, spec_sizes

GAMES, T_MAX, WORKERS = 32, 10, 2


def _median(xs: list[float]) -> float:
    xs = sorted(xs)
    return xs[len(xs) // 2]


def make_window_step(cfg=None, games: int = GAMES, t_max: int = T_MAX, seed: int = 0):
    """``(step, model, trunk, obs, frames)``: ``step()`` runs one window's network work (see the module
    docstring) on random observations ``obs [t_max, games, planes, 8, 8]`` and returns its loss; ``frames`` =
    ``games * t_max``."""
    torch.manual_seed(seed)
    cfg = {"compute_dtype": "float32", **(cfg or {})}  # float32 everywhere, as the figures say
    model = make_actor_critic(cfg)
    trunk = model.module[0].module
    policy = model.get_policy_head().module[0].module
    value = model.get_value_head().module
    planes, actions = spec_sizes(cfg)
    obs = (torch.rand(t_max, games, planes, BOARD, BOARD) < 0.2).float()
    act = torch.randint(actions, (t_max, games))
    adv = torch.randn(t_max, games)

    def step() -> torch.Tensor:
        hidden = torch.stack([trunk(obs[t]) for t in range(t_max)], dim=1)  # [B, T, hidden], graphs kept
        logits = policy(hidden)
        logp = torch.log_softmax(logits, dim=-1)
        chosen = logp.gather(-1, act.T.unsqueeze(-1)).squeeze(-1)
        entropy = -(logp.exp() * logp).sum(-1)
        v = value(hidden).squeeze(-1)
        loss = -(chosen * adv.T).mean() + 0.5 * ((v - adv.T) ** 2).mean() - 0.01 * entropy.mean()
        model.zero_grad(set_to_none=True)
        loss.backward()
        return loss

    return step, model, trunk, obs, games * t_max


def count_train_flops(cfg=None) -> float:
    """FLOPs of one window's network work per frame (FlopCounterMode, forward and backward)."""
    step, _, _, _, frames = make_window_step(cfg)
    with FlopCounterMode(display=False) as fc:
        step()
    return fc.get_total_flops() / frames


def matmul_gflops(n: int = 1024, repeats: int = 5) -> float:
    """GFLOP/s of an ``n x n`` float32 matmul on the current thread count (median of ``repeats``)."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    torch.mm(a, b)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(10):
            torch.mm(a, b)
        times.append((time.perf_counter() - t0) / 10)
    return 2 * n**3 / _median(times) / 1e9


def time_window_step(cfg=None, repeats: int = 7, inner: int = 10) -> float:
    """Median microseconds per frame of :func:`make_window_step`'s window (after 3 warm-up windows)."""
    step, _, _, _, frames = make_window_step(cfg)
    for _ in range(3):
        step()
    train = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            step()
        train.append((time.perf_counter() - t0) / inner / frames * 1e6)
    return _median(train)


def run(quick: bool = False) -> dict[str, dict]:
    """The net figures (see the module docstring)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    auto = str(resolve_compute_dtype("auto")).removeprefix("torch.")
    try:
        repeats, inner = (3, 3) if quick else (7, 10)
        _, _, trunk, obs, frames = make_window_step()
        flops = count_train_flops()
        us = time_window_step(repeats=repeats, inner=inner)
        us_auto = us if auto == "float32" else time_window_step({"compute_dtype": "auto"}, repeats, inner)
        act = []
        with torch.no_grad():
            for _ in range(repeats):
                t0 = time.perf_counter()
                for _ in range(inner):
                    for t in range(obs.shape[0]):
                        trunk(obs[t])
                act.append((time.perf_counter() - t0) / inner / frames * 1e6)
        peak = matmul_gflops(repeats=repeats)
    finally:
        torch.set_num_threads(threads)
    mflop = flops / 1e6
    shape = f"{GAMES} games x t_max {T_MAX}, one thread, float32"
    shape_auto = f"{GAMES} games x t_max {T_MAX}, one thread, compute_dtype auto = {auto} here"
    return {
        "net_train_mflop_per_frame": {"value": mflop, "unit": "MFLOP", "target": None, "reference": shape},
        "net_train_us_per_frame": {"value": us, "unit": "us", "target": None, "reference": shape},
        "net_act_us_per_frame": {"value": _median(act), "unit": "us", "target": None, "reference": "no graph"},
        "net_train_gflops": {"value": mflop / us * 1e3, "unit": "GFLOP/s", "target": None, "reference": shape},
        "cpu_matmul_gflops": {"value": peak, "unit": "GFLOP/s", "target": None, "reference": "1024^2 fp32 mm"},
        "train_frames_per_s_net_bound": {
            "value": WORKERS * 1e6 / us,
            "unit": "frames/s",
            "target": None,
            "reference": "2 workers, network only (issue 13's target 20,000)",
        },
        "train_frames_per_s_peak_bound": {
            "value": WORKERS * peak * 1e3 / mflop,
            "unit": "frames/s",
            "target": None,
            "reference": "2 workers, network only, at the matmul peak",
        },
        "net_train_us_per_frame_auto": {"value": us_auto, "unit": "us", "target": None, "reference": shape_auto},
        "train_frames_per_s_net_bound_auto": {
            "value": WORKERS * 1e6 / us_auto,
            "unit": "frames/s",
            "target": None,
            "reference": f"2 workers, network only, training's dtype ({auto} here)",
        },
    }
