import cProfile, pstats, sys, time, multiprocessing as mp
import torch
from pomrl.a3c.benchmark import bench_config
from pomrl.a3c.runner import _make_model
from pomrl.a3c.shared import make_counters
from pomrl.a3c.worker import WorkerSpec, _work
from pomrl.a3c.factories import make_worker_env, make_demonstrator
is_demo = len(sys.argv) > 1 and sys.argv[1] == "demo"
cfg = bench_config(100, "opp=static", *( ["k=1"] if is_demo else []))
ctx = mp.get_context("spawn")
model, opt, start = _make_model(cfg, None)
counters = make_counters(ctx, 0, 0, 0, 0)
N = int(sys.argv[2]) if len(sys.argv) > 2 else 150
class Q:
    n = 0; t0 = None
    def put(self, m):
        if m[0] == "update":
            self.n += 1
            if self.n == 20: self.t0 = time.perf_counter(); self.f0 = counters.frames.value; pr.enable()
            if self.n == N: pr.disable(); self.t1 = time.perf_counter(); self.f1 = counters.frames.value; counters.stop.set()
q = Q()
pr = cProfile.Profile()
spec = WorkerSpec(rank=0, is_demo=is_demo, seed=1, cfg=cfg, env_factory=make_worker_env, demo_factory=make_demonstrator)
_work(spec, model, opt, counters, q, None)
print("frames/s one worker (profiled):", (q.f1 - q.f0) / (q.t1 - q.t0))
st = pstats.Stats(pr); st.sort_stats("cumulative").print_stats(45)
