import torch, numpy as np
from pomrl.envs.mini_pommerman import MiniPommermanEnv
env = MiniPommermanEnv(num_envs=64, opponent="static", safe_mask=True, seed=3)
td = env.reset()
cnt = np.zeros(6); n = 0; nsafe = []
g = torch.Generator().manual_seed(0)
for t in range(1500):
    m = td["safe_mask"]
    cnt += (~m).sum(0).numpy(); n += m.shape[0]; nsafe.append(m.sum(-1).float().mean().item())
    p = m.float() / m.float().sum(-1, keepdim=True)
    a = torch.multinomial(p, 1, generator=g).squeeze(-1)
    td["action"] = a
    _, td = env.step_and_maybe_reset(td)
print("share of states where each action is unsafe (stop up down left right bomb):", np.round(cnt / n, 3), "mean #safe", np.mean(nsafe))
