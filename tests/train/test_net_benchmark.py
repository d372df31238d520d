"""The net benchmark's FLOP count (pomrl.models.benchmark, ``python -m pomrl.bench --only net``) is the network's
real arithmetic: forward + backward of one window, without the input gradient of the first conv layer."""

import pytest
import torch

from pomrl.models.benchmark import count_train_flops

BOARD_CELLS = 64


def _macs(planes: int, channels: int = 32, layers: int = 4, kernel: int = 3, hidden: int = 128, actions: int = 6):
    """Multiply-adds of one forward per frame, by layer: first conv, the other convs, dense + heads."""
    first = planes * channels * kernel * kernel * BOARD_CELLS
    rest = (layers - 1) * channels * channels * kernel * kernel * BOARD_CELLS
    dense = channels * BOARD_CELLS * hidden + hidden * (actions + 1)
    return first, rest + dense


@pytest.mark.parametrize("danger", [0, 10])
def test_train_flops_are_forward_plus_backward_without_the_input_gradient(danger):
    first, others = _macs(28 + danger)
    # forward: 1x every layer; backward: weight gradients 1x every layer, input gradients 1x all but the first
    expected = 2 * (3 * (first + others) - first)
    got = count_train_flops({"danger_planes": danger})
    assert got == pytest.approx(expected, rel=1e-3)


def test_the_training_dtype_figures_name_the_dtype_auto_gives(monkeypatch):
    from pomrl.models import benchmark

    for dtype, name in [(torch.float32, "float32"), (torch.bfloat16, "bfloat16")]:
        monkeypatch.setattr(benchmark, "resolve_compute_dtype", lambda _name, d=dtype: d)
        timed = []
        monkeypatch.setattr(benchmark, "time_window_step", lambda cfg=None, *a, t=timed, **k: t.append(cfg) or 100.0)
        figs = benchmark.run(quick=True)
        auto = figs["net_train_us_per_frame_auto"]
        assert f"compute_dtype auto = {name} here" in auto["reference"]
        # float32: the float32 window is the training's, timed once; bfloat16: timed again under autocast
        assert timed == ([None] if name == "float32" else [None, {"compute_dtype": "auto"}])
        assert figs["train_frames_per_s_net_bound_auto"]["value"] == pytest.approx(2e6 / auto["value"])
