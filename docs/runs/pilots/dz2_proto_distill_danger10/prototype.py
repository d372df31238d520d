"""Prototype v2: DAgger distillation of a filtered teacher into an unfiltered student; options: focus, lr, danger planes."""
import argparse, time
import numpy as np, torch
from numba import njit
from pomrl.a3c.checkpoint_agent import play_policy_batched
from pomrl.checkpoint import CheckpointPolicy, find_checkpoint, load_checkpoint
from pomrl.envs.games import make_games, reset_games, step_games
from pomrl.evaluate import summarize
from pomrl.models import make_actor_critic
from pomrl.agents.safe_random import danger_timeline, T_MAX
from pomrl.sim.constants import NCELLS

ap = argparse.ArgumentParser()
ap.add_argument("ckpt"); ap.add_argument("--rounds", type=int, default=6); ap.add_argument("--margin", type=float, default=6.0)
ap.add_argument("--per_round", type=int, default=100000); ap.add_argument("--epochs", type=int, default=2)
ap.add_argument("--lr", type=float, default=3e-4); ap.add_argument("--keep_safe", type=float, default=1.0)
ap.add_argument("--danger", type=int, default=0); ap.add_argument("--batch", type=int, default=512)
ap.add_argument("--out", default="/work/runs/distill2_student.pt")
A = ap.parse_args()
torch.manual_seed(0); torch.set_num_threads(2)
K = A.danger

@njit(cache=True)
def danger_bits(states, out):
    cells = np.empty(NCELLS, np.int16); blasts = np.empty(NCELLS, np.int16); expl = np.empty(NCELLS, np.int16)
    deadly = np.empty(T_MAX, np.uint64); blocked = np.empty(T_MAX, np.uint64)
    for b in range(states.shape[0]):
        danger_timeline(states[b], cells, blasts, expl, deadly, blocked)
        for k in range(out.shape[1]):
            out[b, k] = np.int64(deadly[k + 1])

SHIFT = torch.arange(64, dtype=torch.int64)
def bits_to_planes(bb):  # int64 [n, K] -> float [n, K, 8, 8]
    return ((bb[:, :, None] >> SHIFT) & 1).float().view(bb.shape[0], bb.shape[1], 8, 8)

class DangerTrunk(torch.nn.Module):
    def __init__(self, trunk, K):
        super().__init__()
        self.inner = trunk
        conv = trunk.layers[1]  # ConvNet
        first = [m for m in conv.modules() if isinstance(m, torch.nn.Conv2d)][0]
        new = torch.nn.Conv2d(first.in_channels + K, first.out_channels, first.kernel_size, padding=first.padding)
        with torch.no_grad():
            new.weight.zero_(); new.weight[:, : first.in_channels] = first.weight; new.bias.copy_(first.bias)
        for name, m in conv.named_modules():
            for cn, c in m.named_children():
                if c is first:
                    setattr(m, cn, new)
        self.extra = None
    def forward(self, x):
        return self.inner(torch.cat([x, self.extra.to(x.dtype)], 1))

data = load_checkpoint(find_checkpoint(A.ckpt), kinds=("train", "model"))
mcfg = dict(data["config"]["model"]); scfg = dict(mcfg, action_filter="none")
teacher = make_actor_critic(mcfg); teacher.load_state_dict(data["model"])
student = make_actor_critic(scfg); student.load_state_dict(data["model"])
t_trunk, t_head = teacher.module[0].module, teacher.get_policy_head().module[0].module
s_head = student.get_policy_head().module[0].module
if K:
    student.module[0].module = DangerTrunk(student.module[0].module, K)
s_trunk = student.module[0].module
print(s_trunk)
params = list(s_trunk.parameters()) + list(s_head.parameters())
opt = torch.optim.Adam(params, lr=A.lr)

def s_forward(obs, states_bb):
    if K:
        s_trunk.extra = bits_to_planes(states_bb)
    return s_head(s_trunk(obs))

B = 256
g = make_games(B, "static", safe_mask=True, seed=123)
out = reset_games(g)
obs, safe, st = out.obs.copy(), out.safe_mask.copy(), out.state.copy()
OBS, SAFE, TP, BB = [], [], [], []
def dbits(states):
    bb = np.zeros((states.shape[0], max(K, 1)), np.int64)
    danger_bits(states, bb)
    return bb

def collect(n, beta, rng):
    global obs, safe, st
    use_student = rng.random(B) < beta
    got = 0
    while got < n:
        o = torch.from_numpy(obs); m = torch.from_numpy(safe); bb = dbits(st)
        with torch.no_grad():
            tp = torch.softmax(t_head(t_trunk(o)).masked_fill(~m, float("-inf")), -1)
            sp = torch.softmax(s_forward(o, torch.from_numpy(bb)), -1)
        p = torch.where(torch.from_numpy(use_student)[:, None], sp, tp)
        a = torch.multinomial(p, 1).squeeze(-1).numpy().astype(np.int64)
        keep = (~safe).any(-1) | (rng.random(B) < A.keep_safe)
        OBS.append(obs[keep].astype(np.float16)); SAFE.append(safe[keep].copy()); TP.append(tp.numpy()[keep]); BB.append(bb[keep])
        got += int(keep.sum())
        o2 = step_games(g, a)
        done = o2.done[:, 0]
        obs, safe, st = o2.obs.copy(), o2.safe_mask.copy(), o2.state.copy()
        if done.any():
            r = reset_games(g, mask=done)
            obs[done], safe[done], st[done] = r.obs[done], r.safe_mask[done], r.state[done]
            use_student[done] = rng.random(int(done.sum())) < beta

def train(epochs):
    X = torch.from_numpy(np.concatenate(OBS)); S = torch.from_numpy(np.concatenate(SAFE))
    P = torch.from_numpy(np.concatenate(TP)); Bb = torch.from_numpy(np.concatenate(BB))
    n = X.shape[0]
    for ep in range(epochs):
        perm = torch.randperm(n); tot = np.zeros(3); k = 0
        for i in range(0, n - A.batch + 1, A.batch):
            idx = perm[i : i + A.batch]
            x, s, p = X[idx].float(), S[idx], P[idx]
            z = s_forward(x, Bb[idx])
            logp = torch.log_softmax(z, -1)
            ce = -(p * logp.clamp_min(-30)).sum(-1).mean()
            lse_safe = torch.logsumexp(z.masked_fill(~s, float("-inf")), -1, keepdim=True)
            hinge = (torch.relu(z - lse_safe + A.margin) * (~s)).sum(-1).mean()
            loss = ce + hinge
            opt.zero_grad(); loss.backward(); opt.step()
            with torch.no_grad():
                um = (logp.exp() * (~s)).sum(-1).mean()
            tot += [ce.item(), hinge.item(), um.item()]; k += 1
        print(f"  epoch {ep} n={n} ce {tot[0]/k:.4f} hinge {tot[1]/k:.4f} umass {tot[2]/k:.5f}", flush=True)

class StudentPolicy(CheckpointPolicy):
    def probs(self, states, seats, slots=None):
        if K:
            s_trunk.extra = bits_to_planes(torch.from_numpy(dbits(np.ascontiguousarray(states))))
        return super().probs(states, seats, slots)

def evaluate(games=200):
    student.eval()
    pol = StudentPolicy(student, greedy=False)
    s = summarize(play_policy_batched(pol, "static", games, 0, "random_corners", "paper", sample=True))
    student.train()
    return f"W/L/T {s['W']}/{s['L']}/{s['T']} mean {s['mean_reward']:.3f} suicides {s['suicides']}"

rng = np.random.default_rng(0); t0 = time.time()
print("start:", evaluate(), flush=True)
for r in range(A.rounds):
    beta = 0.0 if r == 0 else 1.0
    collect(A.per_round, beta, rng)
    print(f"round {r} collected (beta {beta}) total {sum(len(x) for x in OBS)} t={time.time()-t0:.0f}s", flush=True)
    train(A.epochs)
    print(f"round {r} eval: {evaluate()} t={time.time()-t0:.0f}s", flush=True)
    torch.save({"model": student.state_dict(), "config": scfg, "K": K}, A.out)
