"""Test actors shared by several test folders (tests/ is on sys.path through tests/conftest.py)."""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModuleBase


class ConstantActor(TensorDictModuleBase):
    """An actor that always plays ``action`` (to tell its moves from the planner's)."""

    def __init__(self, action: int):
        super().__init__()
        self.a = action
        self.in_keys, self.out_keys = ["seat"], ["action"]

    def forward(self, td):
        td.set("action", torch.full_like(td.get("seat"), self.a))
        return td
