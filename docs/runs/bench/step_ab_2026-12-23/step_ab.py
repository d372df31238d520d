"""In-process A/B of the simulator's step (docs/benchmarks.md, "The flames drawn where they change"): the step of
an older commit (default 165e3e1) against the checkout's, compiled side by side, alternated on the same random
streams; medians of ns per step. Run from the repository root: python docs/runs/bench/step_ab_2026-12-23/step_ab.py"""
import pathlib, subprocess, sys, tempfile, time
import numpy as np
from numba import njit
OLD = sys.argv[1] if len(sys.argv) > 1 else "165e3e1"
tmp = pathlib.Path(tempfile.mkdtemp()) / "oldsim"
tmp.mkdir()
(tmp / "__init__.py").write_text("")
for name in ("core.py", "constants.py"):
    (tmp / name).write_text(subprocess.check_output(["git", "show", f"{OLD}:src/pomrl/sim/{name}"], text=True))
sys.path.insert(0, str(tmp.parent))
from oldsim import core as old
from pomrl.sim import core as new
from pomrl.sim.constants import START_REFERENCE, STATE_SIZE
from pomrl.sim.generate import reset
from pomrl.sim.rng import make_rng, randint
from pomrl.mcts.benchmark import midgame_states

def make_loop(step_ws, copy_state, is_done):
    @njit
    def loop(bank, n_steps, rng, ws, s):
        steps = 0; i = 0
        copy_state(s, bank[0])
        while steps < n_steps:
            step_ws(s, randint(rng, 6), randint(rng, 6), ws)
            steps += 1
            if is_done(s):
                i = (i + 1) % bank.shape[0]
                copy_state(s, bank[i])
        return steps
    @njit
    def playouts(roots, n, depth, rng, ws, s):
        steps = 0
        for k in range(n):
            copy_state(s, roots[k % roots.shape[0]])
            for d in range(depth):
                step_ws(s, randint(rng, 6), randint(rng, 6), ws)
                steps += 1
                if is_done(s):
                    break
        return steps
    return loop, playouts

L = {"old": make_loop(old.step_ws, old.copy_state, old.is_done), "new": make_loop(new.step_ws, new.copy_state, new.is_done)}
bank = np.zeros((256, STATE_SIZE), np.int16)
for g in range(256):
    reset(bank[g], make_rng(1000 + g), START_REFERENCE)
mid = midgame_states(24)
ws = new.new_workspace(); s = new.new_state()
# same results check
for name in L:
    L[name][0](bank, 1000, make_rng(1), ws, s)
sa = s.copy(); L["old"][0](bank, 20000, make_rng(5), ws, s); a = s.copy()
L["new"][0](bank, 20000, make_rng(5), ws, s); b = s.copy()
print("same final state after 20000 steps:", bool((a == b).all()))
res = {("loop", n): [] for n in L} | {("playouts", n): [] for n in L}
for rep in range(40):
    for name in (("old", "new") if rep % 2 == 0 else ("new", "old")):
        loop, play = L[name]
        t0 = time.perf_counter(); n = loop(bank, 500_000, make_rng(rep), ws, s); t1 = time.perf_counter()
        res[("loop", name)].append((t1 - t0) / n * 1e9)
        t0 = time.perf_counter(); n = play(mid, 24 * 200, 25, make_rng(rep), ws, s); t1 = time.perf_counter()
        res[("playouts", name)].append((t1 - t0) / n * 1e9)
for kind in ("loop", "playouts"):
    o, nw = np.median(res[(kind, "old")]), np.median(res[(kind, "new")])
    ratios = np.array(res[(kind, "new")]) / np.array(res[(kind, "old")])
    print(f"{kind:9s} ns/step (incl. copies on resets) old {o:6.1f}  new {nw:6.1f}  new/old {nw/o:.3f}  paired ratio median {np.median(ratios):.3f} range {ratios.min():.3f}-{ratios.max():.3f}")
