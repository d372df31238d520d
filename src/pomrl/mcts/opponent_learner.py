"""Training the learned opponent model (``demo.opponent_model: learned``) in torch; the compiled half, the
features and the forward pass the search runs, is :mod:`pomrl.mcts.opponent_model` (layouts there)."""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from ..sim.constants import NUM_ACTIONS
from .opponent_model import DEFAULT_HIDDEN, NUM_FEATURES, num_weights, opp_features_dense_batch


class OpponentNet(nn.Module):
    """The torch twin of the compiled model: ``logits = out(relu(hidden(x)))`` on dense features ``x [n,
    NUM_FEATURES]`` (two ``nn.Linear``; their weights row-major are the compiled layout). The output layer starts
    at zero, so an untrained model is the uniform (random) opponent."""

    def __init__(self, hidden: int = DEFAULT_HIDDEN) -> None:
        super().__init__()
        if isinstance(hidden, bool) or not isinstance(hidden, int) or hidden < 1:
            raise ValueError(f"hidden: expected an integer >= 1, got {hidden!r}")
        self.hidden = hidden
        self.hidden_layer = nn.Linear(NUM_FEATURES, hidden)
        nn.init.normal_(self.hidden_layer.weight, std=math.sqrt(2.0 / 50.0))  # about 50 active inputs
        nn.init.zeros_(self.hidden_layer.bias)
        self.out = nn.Linear(hidden, NUM_ACTIONS)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.out(torch.relu(self.hidden_layer(x)))

    @torch.no_grad()
    def write_weights(self, flat: np.ndarray) -> None:
        """Copy the parameters into the flat float32 array ``flat`` (in place; the compiled layout)."""
        parts = [self.hidden_layer.weight, self.hidden_layer.bias, self.out.weight, self.out.bias]
        np.copyto(flat, torch.cat([p.detach().reshape(-1) for p in parts]).numpy())

    def flat_weights(self) -> np.ndarray:
        """A new flat float32 array of the parameters."""
        flat = np.zeros(num_weights(self.hidden), dtype=np.float32)
        self.write_weights(flat)
        return flat


class OpponentModelLearner:
    """Online training of an :class:`OpponentNet` on (state, opponent seat, opponent action) samples.

    ``weights`` (float32, flat) is what the compiled search reads; it is rewritten in place after every update,
    so a search holding it sees the new model at once. :meth:`update` featurizes a window's samples, measures
    the current model's accuracy on them (before learning from them: a held-out figure), adds them to a
    ring buffer of the last ``buffer`` samples and takes ``steps`` Adam steps (learning rate ``lr``) on random
    minibatches of up to ``batch_size`` from the buffer.
    """

    def __init__(
        self,
        hidden: int = DEFAULT_HIDDEN,
        lr: float = 1e-2,
        steps: int = 4,
        batch_size: int = 256,
        buffer: int = 4096,
        seed: int = 0,
    ) -> None:
        if not (isinstance(lr, int | float) and math.isfinite(lr) and lr > 0):
            raise ValueError(f"opp_model_lr: expected a number > 0, got {lr!r}")
        for name, v, lo in (("opp_model_steps", steps, 0), ("batch_size", batch_size, 1), ("buffer", buffer, 1)):
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ValueError(f"{name}: expected an integer >= {lo}, got {v!r}")
        gen = torch.Generator().manual_seed(int(seed))
        with torch.random.fork_rng():
            torch.manual_seed(int(torch.randint(0, 2**31 - 1, (1,), generator=gen)))
            self.net = OpponentNet(hidden)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=float(lr))
        self.steps, self.batch_size = steps, batch_size
        self.weights = self.net.flat_weights()
        self.x = torch.zeros(buffer, NUM_FEATURES)
        self.y = torch.zeros(buffer, dtype=torch.int64)
        self.size = 0
        self.head = 0
        self.rng = np.random.default_rng(int(seed))

    def features(self, states: np.ndarray, seats: np.ndarray) -> torch.Tensor:
        """Dense features [n, NUM_FEATURES] of player ``seats`` in ``states`` (int16 [n, S])."""
        out = np.zeros((states.shape[0], NUM_FEATURES), dtype=np.float32)
        opp_features_dense_batch(
            np.ascontiguousarray(states, dtype=np.int16), np.ascontiguousarray(seats, dtype=np.int64), out
        )
        return torch.from_numpy(out)

    def update(self, states: np.ndarray, seats: np.ndarray, actions: np.ndarray) -> float:
        """Learn from the moves ``actions [n]`` that player ``seats [n]`` made in ``states [n, S]``; returns the
        model's accuracy on them before the update (NaN for no sample)."""
        n = int(states.shape[0])
        if n == 0:
            return math.nan
        x = self.features(states, seats)
        y = torch.as_tensor(np.asarray(actions), dtype=torch.int64).reshape(-1)
        with torch.no_grad():
            acc = float((self.net(x).argmax(-1) == y).float().mean())
        cap = self.x.shape[0]
        take = min(n, cap)
        pos = (self.head + np.arange(take)) % cap
        self.x[pos] = x[-take:]
        self.y[pos] = y[-take:]
        self.head = int((self.head + take) % cap)
        self.size = min(cap, self.size + take)
        for _ in range(self.steps):
            rows = torch.from_numpy(self.rng.integers(0, self.size, min(self.batch_size, self.size)))
            loss = nn.functional.cross_entropy(self.net(self.x[rows]), self.y[rows])
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
        self.net.write_weights(self.weights)
        return acc
