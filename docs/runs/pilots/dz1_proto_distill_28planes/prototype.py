"""Prototype: DAgger distillation of a filtered teacher into an unfiltered student (same net)."""

import sys
import time

import numpy as np
import torch

from pomrl.a3c.checkpoint_agent import play_policy_batched
from pomrl.checkpoint import find_checkpoint, load_checkpoint, policy_from_weights
from pomrl.envs.games import make_games, reset_games, step_games
from pomrl.evaluate import summarize
from pomrl.models import make_actor_critic

ckpt = sys.argv[1]
rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 5
margin = float(sys.argv[3]) if len(sys.argv) > 3 else 6.0
per_round = int(sys.argv[4]) if len(sys.argv) > 4 else 100_000
epochs = int(sys.argv[5]) if len(sys.argv) > 5 else 2
torch.manual_seed(0)
torch.set_num_threads(2)
data = load_checkpoint(find_checkpoint(ckpt), kinds=("train", "model"))
mcfg = dict(data["config"]["model"])
teacher = make_actor_critic(mcfg)
teacher.load_state_dict(data["model"])
scfg = dict(mcfg, action_filter="none")
student = make_actor_critic(scfg)
student.load_state_dict(data["model"])
t_trunk, t_head = teacher.module[0].module, teacher.get_policy_head().module[0].module
s_trunk, s_head = student.module[0].module, student.get_policy_head().module[0].module
params = list(s_trunk.parameters()) + list(s_head.parameters())
opt = torch.optim.Adam(params, lr=3e-4)

B = 256
g = make_games(B, "static", safe_mask=True, seed=123)
out = reset_games(g)
obs, safe = out.obs.copy(), out.safe_mask.copy()
OBS, SAFE, TP = [], [], []


def collect(n, beta, rng):
    """n states, acting with the student with prob beta per game-episode (else teacher)."""
    global obs, safe
    use_student = rng.random(B) < beta
    got = 0
    while got < n:
        o = torch.from_numpy(obs)
        m = torch.from_numpy(safe)
        with torch.no_grad():
            tl = t_head(t_trunk(o)).masked_fill(~m, float("-inf"))
            tp = torch.softmax(tl, -1)
            sl = s_head(s_trunk(o))
            sp = torch.softmax(sl, -1)
        p = torch.where(torch.from_numpy(use_student)[:, None], sp, tp)
        a = torch.multinomial(p, 1).squeeze(-1).numpy().astype(np.int64)
        OBS.append(obs.astype(np.float16))
        SAFE.append(safe.copy())
        TP.append(tp.numpy().astype(np.float32))
        got += B
        o2 = step_games(g, a)
        done = o2.done[:, 0]
        obs, safe = o2.obs.copy(), o2.safe_mask.copy()
        if done.any():
            r = reset_games(g, mask=done)
            obs[done], safe[done] = r.obs[done], r.safe_mask[done]
            use_student[done] = rng.random(int(done.sum())) < beta


def train(epochs):
    X = torch.from_numpy(np.concatenate(OBS))
    S = torch.from_numpy(np.concatenate(SAFE))
    P = torch.from_numpy(np.concatenate(TP))
    n = X.shape[0]
    for ep in range(epochs):
        perm = torch.randperm(n)
        tot = {"ce": 0.0, "hinge": 0.0, "umass": 0.0, "k": 0}
        for i in range(0, n - 511, 512):
            idx = perm[i : i + 512]
            x, s, p = X[idx].float(), S[idx], P[idx]
            z = s_head(s_trunk(x))
            logp = torch.log_softmax(z, -1)
            ce = -(p * logp.clamp_min(-30)).sum(-1).mean()
            lse_safe = torch.logsumexp(z.masked_fill(~s, float("-inf")), -1, keepdim=True)
            hinge = (torch.relu(z - lse_safe + margin) * (~s)).sum(-1).mean()
            loss = ce + hinge
            opt.zero_grad()
            loss.backward()
            opt.step()
            with torch.no_grad():
                um = (logp.exp() * (~s)).sum(-1).mean()
            tot["ce"] += ce.item()
            tot["hinge"] += hinge.item()
            tot["umass"] += um.item()
            tot["k"] += 1
        k = tot["k"]
        print(f"  epoch {ep} n={n} ce {tot['ce']/k:.4f} hinge {tot['hinge']/k:.4f} umass {tot['umass']/k:.5f}", flush=True)


def evaluate(games=200):
    pol = policy_from_weights(student.state_dict(), scfg, greedy=False)
    res = play_policy_batched(pol, "static", games, 0, "random_corners", "paper", sample=True)
    s = summarize(res)
    return f"W/L/T {s['W']}/{s['L']}/{s['T']} mean {s['mean_reward']:.3f} suicides {s['suicides']}"


rng = np.random.default_rng(0)
t0 = time.time()
print("start (student = teacher weights, unfiltered):", evaluate(), flush=True)
for r in range(rounds):
    beta = 0.0 if r == 0 else 1.0
    collect(per_round, beta, rng)
    print(f"round {r} collected (beta {beta}) total {sum(len(x) for x in OBS)} t={time.time()-t0:.0f}s", flush=True)
    train(epochs)
    print(f"round {r} eval: {evaluate()} t={time.time()-t0:.0f}s", flush=True)
torch.save({"model": student.state_dict(), "config": scfg}, "/work/runs/distill_student.pt")
