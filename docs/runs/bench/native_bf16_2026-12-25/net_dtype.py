import time, torch
from pomrl.models.benchmark import make_window_step
from pomrl.models.actor_critic import resolve_compute_dtype
torch.set_num_threads(1)
print("auto ->", resolve_compute_dtype("auto"))
def t(cfg, reps=30):
    step, model, trunk, obs, frames = make_window_step(cfg)
    for _ in range(5): step()
    xs=[]
    for _ in range(reps):
        t0=time.perf_counter(); step(); xs.append(time.perf_counter()-t0)
    xs.sort(); return xs[len(xs)//2]/frames*1e6, xs[0]/frames*1e6
for r in range(2):
    for cfg in [{"compute_dtype":"float32"},{"compute_dtype":"bfloat16"}]:
        print(cfg, "us/frame median %.1f min %.1f" % t(cfg))
