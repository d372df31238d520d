import time, torch
from pomrl.models.actor_critic import make_actor_critic, BOARD, spec_sizes
torch.set_num_threads(1)
def build(dt):
    torch.manual_seed(0)
    cfg={"compute_dtype":dt}
    m=make_actor_critic(cfg); trunk=m.module[0].module
    pol=m.get_policy_head().module[0].module; val=m.get_value_head().module
    planes,acts=spec_sizes(cfg)
    obs=(torch.rand(10,32,planes,BOARD,BOARD)<0.2).float()
    return m,trunk,pol,val,obs
def loss_of(hidden,pol,val):
    logits=pol(hidden); v=val(hidden)
    return logits.logsumexp(-1).mean()+ (v**2).mean()
def A(m,trunk,pol,val,obs):
    t0=time.perf_counter()
    hs=[trunk(obs[t]) for t in range(10)]
    t1=time.perf_counter()
    h=torch.stack(hs,1); l=loss_of(h,pol,val); m.zero_grad(set_to_none=True); l.backward()
    return t1-t0, time.perf_counter()-t1
def B(m,trunk,pol,val,obs):
    t0=time.perf_counter()
    with torch.no_grad():
        hs=[trunk(obs[t]) for t in range(10)]
    t1=time.perf_counter()
    h=trunk(obs.reshape(320,*obs.shape[2:])); l=loss_of(h,pol,val); m.zero_grad(set_to_none=True); l.backward()
    return t1-t0, time.perf_counter()-t1
res={}
for dt in ["float32","bfloat16"]:
    b=build(dt)
    for f in (A,B):
        for _ in range(5): f(*b)
        res[(dt,f.__name__)]=[]
for rep in range(40):
    for dt in ["float32","bfloat16"]:
        b=build(dt) if rep==0 else bs[dt]
        if rep==0:
            bs=globals().setdefault("bs",{}); bs[dt]=b
        for f in (A,B):
            res[(dt,f.__name__)].append(f(*b))
for k,v in res.items():
    act=sorted(x[0] for x in v); rest=sorted(x[1] for x in v)
    tot=sorted(x[0]+x[1] for x in v)
    print(k, "act %.1f  loss+bwd %.1f  total %.1f us/frame (min total %.1f)"%(act[20]/320*1e6, rest[20]/320*1e6, tot[20]/320*1e6, tot[0]/320*1e6))
