#!/usr/bin/env python3
"""Benchmark (not a test): environment steps per second of the Python module.

Side by side in one process, alternating rounds (median of --rounds):
  * python-vector: VectorGoalEnv(64) stepped from a Python loop, a numpy policy
    u = tanh(w . obs + c) computed on the (64, 12) float32 observations;
  * cpp-vector:    the same VectorGoalEnv object stepped by a C++ loop with the same policy
    (no Python per tick): the peer the Python loop is judged against (target <= 1.5x);
  * python-single: one GoalEnv stepped from a plain Python loop, the same policy;
and, from `fizzy bench --only learning --json` (a separate process, --with-cli), the C++
learners' rollout figure (PPO, 16 envs, its networks in the loop).

    /usr/bin/python3 bench/python_vec_env.py [--envs 64] [--ticks 2000] [--rounds 3] [--threads 0]
                                              [--with-cli build/apps/fizzy] [--json]
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import time

import numpy as np

import fizzy


def python_vector(venv, w, c, ticks):
    obs, _ = venv.reset(seed=1)
    t0 = time.perf_counter()
    for _ in range(ticks):
        obs, *_ = venv.step(np.tanh(obs @ w + c))
    return venv.num_envs * ticks / (time.perf_counter() - t0)


def cpp_vector(venv, w, c, ticks):
    venv.reset(seed=1)
    wall = venv._core.bench_cpp_loop(ticks, w.astype(np.float64), c)
    return venv.num_envs * ticks / wall


def python_single(env, w, c, ticks):
    obs, _ = env.reset(seed=1)
    t0 = time.perf_counter()
    for _ in range(ticks):
        obs, r, term, trunc, _ = env.step(np.tanh(obs @ w + c)[None])
        if term or trunc:
            obs, _ = env.reset()
    return ticks / (time.perf_counter() - t0)


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--ticks", type=int, default=2000, help="vector steps per round")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--with-cli", metavar="FIZZY", help="also run FIZZY bench --only learning --json")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()

    w = np.random.default_rng(0).normal(scale=0.3, size=12).astype(np.float32)
    c = np.float32(0.1)
    venv = fizzy.VectorGoalEnv(args.envs, seed=0, threads=args.threads)
    env = fizzy.GoalEnv()
    load0 = os.getloadavg()
    res = {"python_vector": [], "cpp_vector": [], "python_single": []}
    python_vector(venv, w, c, 50)  # warm-up
    for _ in range(args.rounds):
        res["python_vector"].append(python_vector(venv, w, c, args.ticks))
        res["cpp_vector"].append(cpp_vector(venv, w, float(c), args.ticks))
        res["python_single"].append(python_single(env, w, c, max(200, args.ticks * args.envs // 16)))
    med = {k: statistics.median(v) for k, v in res.items()}
    out = {
        "machine": {"cpu": cpu_name(), "cores": os.cpu_count(), "loadavg_before": load0,
                    "loadavg_after": os.getloadavg()},
        "envs": args.envs, "threads": venv.threads, "ticks": args.ticks, "rounds": args.rounds,
        "steps_per_s": med, "all_rounds": res,
        "cpp_over_python_vector": med["cpp_vector"] / med["python_vector"],
        "python_vector_over_single": med["python_vector"] / med["python_single"],
    }
    if args.with_cli:
        r = subprocess.run([args.with_cli, "bench", "--only", "learning", "--json"], capture_output=True,
                           text=True, check=True)
        j = json.loads(r.stdout)
        j = j.get("learning", j)
        out["cli_learning_rollout_steps_per_s"] = {"ppo": j["ppo"]["rollout_steps_per_s"],
                                                  "sac": j["sac"]["rollout_steps_per_s"]}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    m = out["machine"]
    print(f"{m['cpu']}, {m['cores']} cores, load {m['loadavg_before'][0]:.1f} -> {m['loadavg_after'][0]:.1f}; "
          f"{args.envs} envs, {venv.threads} threads, median of {args.rounds} rounds")
    print(f"  VectorGoalEnv, Python loop + numpy policy: {med['python_vector']:10.0f} env steps/s")
    print(f"  same env, C++ loop, same policy:           {med['cpp_vector']:10.0f} env steps/s "
          f"(C++ / Python = {out['cpp_over_python_vector']:.2f})")
    print(f"  GoalEnv, plain Python single-env loop:     {med['python_single']:10.0f} env steps/s "
          f"(vector / single = {out['python_vector_over_single']:.1f}x)")
    if args.with_cli:
        cl = out["cli_learning_rollout_steps_per_s"]
        print(f"  fizzy bench --only learning rollout (16 envs, networks): PPO {cl['ppo']:.0f}, SAC {cl['sac']:.0f} steps/s")


if __name__ == "__main__":
    main()
