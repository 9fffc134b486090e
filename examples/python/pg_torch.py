#!/usr/bin/env python3
"""A short policy-gradient training in PyTorch on fizzy.VectorGoalEnv: PPO's clipped
objective with a value baseline (GAE), 64 goal tasks stepped by the C++ core, a small
Gaussian MLP on the 12 observations. It learns visibly within a few hundred thousand
steps: the mean return and the success rate rise over the iterations (printed, and
checked by the slow test).

    /usr/bin/python3 examples/python/pg_torch.py --iterations 30

Each iteration starts a fresh episode in every env (their seeded streams continue), runs
it to its end (at most 200 ticks of 0.1 s), then takes `epochs` passes of minibatch Adam
steps on
    L = - E[min(rho A, clip(rho, 1 - 0.2, 1 + 0.2) A)] + 0.5 E[(V(s) - R)^2],
    rho = pi(a|s) / pi_old(a|s),  A = GAE(gamma, lambda) normalized,  R = A + V_old(s).
Episode ends (arrival, or the 20 s limit) are treated as terminal.
"""
import argparse
import time

import numpy as np
import torch

import fizzy

# observation scales: accelerometer ~g, gyro ~rad/s, quaternion ~1, goal vector ~m
OBS_SCALE = torch.tensor([0.1] * 3 + [0.2] * 3 + [1.0] * 4 + [0.5] * 2)
N_FEATURES = 12 + 4


def features(obs):
    """The scaled observation plus the goal direction in the IMU frame and the distance:
    the 12 numbers hold them (goal vector and orientation), but a small network trained
    for a minute finds them more easily spelled out. g_IMU = q^-1 g q for q = (w, v)."""
    q, g = obs[:, 6:10], torch.nn.functional.pad(obs[:, 10:12], (0, 1))
    w, v = q[:, :1], -q[:, 1:]
    t = 2.0 * torch.linalg.cross(v, g)
    g_imu = g + w * t + torch.linalg.cross(v, t)
    d = g.norm(dim=1, keepdim=True)
    return torch.cat([obs * OBS_SCALE, g_imu / (d + 1e-6), d], dim=1)


def mlp(out):
    return torch.nn.Sequential(torch.nn.Linear(N_FEATURES, 64), torch.nn.Tanh(), torch.nn.Linear(64, 64),
                               torch.nn.Tanh(), torch.nn.Linear(64, out))


class ActorCritic(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.pi, self.v = mlp(1), mlp(1)
        self.log_std = torch.nn.Parameter(torch.full((1,), -0.5))

    def dist(self, obs):
        return torch.distributions.Normal(self.pi(features(obs)), self.log_std.exp())

    def value(self, obs):
        return self.v(features(obs)).squeeze(-1)


def collect(venv, ac, max_ticks=200):
    """One episode per env: arrays (T, n) of obs, actions, log-probs, rewards, alive masks."""
    n = venv.num_envs
    obs, _ = venv.reset()
    alive = np.ones(n, dtype=bool)
    buf = {k: [] for k in ("obs", "act", "logp", "rew", "mask", "val")}
    success = np.zeros(n, dtype=bool)
    ret = np.zeros(n)
    with torch.no_grad():
        for _ in range(max_ticks):
            o = torch.from_numpy(obs)
            d = ac.dist(o)
            a = d.sample()
            buf["obs"].append(o)
            buf["act"].append(a)
            buf["logp"].append(d.log_prob(a).squeeze(1))
            buf["val"].append(ac.value(o))
            obs, r, term, trunc, info = venv.step(a.numpy())
            buf["rew"].append(np.where(alive, r, 0.0))
            buf["mask"].append(alive.copy())
            ret += np.where(alive, r, 0.0)
            success |= alive & info["success"]
            alive &= ~(term | trunc)
            if not alive.any():
                break
    out = {k: torch.stack(v) for k, v in buf.items() if k in ("obs", "act", "logp", "val")}
    out["rew"] = torch.from_numpy(np.array(buf["rew"], dtype=np.float32))
    out["mask"] = torch.from_numpy(np.array(buf["mask"]))
    return out, ret.mean(), success.mean()


def gae(rew, val, mask, gamma, lam):
    T = rew.shape[0]
    adv = torch.zeros_like(rew)
    last = torch.zeros(rew.shape[1])
    for t in reversed(range(T)):
        next_alive = mask[t + 1].float() if t + 1 < T else torch.zeros(rew.shape[1])
        next_val = val[t + 1] if t + 1 < T else torch.zeros(rew.shape[1])
        delta = rew[t] + gamma * next_val * next_alive - val[t]
        last = delta + gamma * lam * next_alive * last
        adv[t] = last
    return adv


def plot_curve(history, args):
    """Mean return and success rate against environment steps, one point per iteration."""
    import matplotlib
    import matplotlib.ticker
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ret, succ, steps = (np.array(c) for c in zip(*history))
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.2))
    ax[0].plot(steps, ret, "-o", ms=3)
    ax[0].set(xlabel="environment steps", ylabel="mean episode return")
    ax[1].plot(steps, 100 * succ, "-o", ms=3)
    ax[1].set(xlabel="environment steps", ylabel="success (%)", ylim=(0, 100))
    for a in ax:
        a.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:.0f}k"))
    fig.suptitle(f"PyTorch policy gradient on fizzy.VectorGoalEnv({args.envs}), design {args.design}, seed {args.seed}")
    fig.tight_layout()
    fig.savefig(args.plot, dpi=120)
    print(f"training curve: {args.plot}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=30)
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--design", default="optimized")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--minibatch", type=int, default=1024)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--lam", type=float, default=0.95)
    p.add_argument("--threads", type=int, default=0, help="env threads (0: all cores)")
    p.add_argument("--plot", help="write the training curve (return and success per iteration) to this image")
    args = p.parse_args()

    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    rng = np.random.default_rng(args.seed)
    venv = fizzy.VectorGoalEnv(args.envs, design=args.design, seed=args.seed, threads=args.threads)
    ac = ActorCritic()
    opt = torch.optim.Adam(ac.parameters(), lr=args.lr)
    history, steps, t0 = [], 0, time.time()
    for it in range(args.iterations):
        b, ret, succ = collect(venv, ac)
        adv = gae(b["rew"], b["val"], b["mask"], args.gamma, args.lam)
        m = b["mask"].reshape(-1)
        obs, act = b["obs"].reshape(-1, 12)[m], b["act"].reshape(-1, 1)[m]
        logp_old, adv, val_old = b["logp"].reshape(-1)[m], adv.reshape(-1)[m], b["val"].reshape(-1)[m]
        target = adv + val_old
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        n = len(adv)
        steps += n
        for _ in range(args.epochs):
            perm = torch.from_numpy(rng.permutation(n))
            for s in range(0, n, args.minibatch):
                i = perm[s:s + args.minibatch]
                d = ac.dist(obs[i])
                rho = (d.log_prob(act[i]).squeeze(1) - logp_old[i]).exp()
                pg = -torch.min(rho * adv[i], rho.clamp(0.8, 1.2) * adv[i]).mean()
                vl = 0.5 * ((ac.value(obs[i]) - target[i]) ** 2).mean()
                opt.zero_grad()
                (pg + 0.5 * vl).backward()
                torch.nn.utils.clip_grad_norm_(ac.parameters(), 0.5)
                opt.step()
        history.append((ret, succ, steps))
        print(f"iteration {it:3d}: mean return {ret:7.2f}  success {100 * succ:5.1f} %  "
              f"std {ac.log_std.exp().item():.2f}  ({steps} steps, {time.time() - t0:.1f} s)", flush=True)
    k = max(1, min(5, args.iterations // 4))
    first, last = np.mean(history[:k], axis=0), np.mean(history[-k:], axis=0)
    if args.plot:
        plot_curve(history, args)
    print(f"first {k} iterations: return {first[0]:.2f}, success {100 * first[1]:.1f} %")
    print(f"last {k} iterations: return {last[0]:.2f}, success {100 * last[1]:.1f} %")


if __name__ == "__main__":
    main()
