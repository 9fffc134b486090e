#!/usr/bin/env python3
"""Table I rows for VMC from Python, the numbers of `fizzy evaluate --json`, and the same
trials driven by a Python controller (a callable on batches of observations).

    /usr/bin/python3 examples/python/vmc_evaluation.py --trials 500
"""
import argparse

import numpy as np

import fizzy


def row(name, r):
    return (f"{name:<28} success {100 * r['success_rate']:5.1f} %  time {r['median_time_s']:5.2f} s "
            f"[{r['p05_time_s']:.2f}, {r['p95_time_s']:.2f}]  contact flags {100 * r['contact_flag_rate']:.0f} %")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=500)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0)
    args = p.parse_args()

    for design in ("original", "optimized"):
        r = fizzy.evaluate("vmc", design=design, trials=args.trials, seed=args.seed, threads=args.threads)
        print(row(f"VMC, {design}", r))
    r = fizzy.evaluate("vmc", design="original", trials=args.trials, seed=args.seed, threads=args.threads,
                       stiffen=False)
    print(row("VMC without stiffening", r))

    # A hand-written observation-feedback controller in numpy: steer the motor by the goal
    # direction seen in the IMU frame (crude, for illustration).
    def goal_feedback(obs):
        q = obs[:, 6:10].astype(np.float64)
        g = np.zeros((len(obs), 3))
        g[:, :2] = obs[:, 10:12]
        w, v = q[:, :1], q[:, 1:]
        # goal vector in the IMU frame: q^-1 g q
        t = 2.0 * np.cross(-v, g)
        g_imu = g + w * t + np.cross(-v, t)
        return np.clip(2.0 * g_imu[:, 2] - 0.5 * obs[:, 3], -1.0, 1.0)

    r = fizzy.evaluate(goal_feedback, design="original", trials=args.trials, seed=args.seed,
                       threads=args.threads)
    print(row("numpy goal feedback", r))


if __name__ == "__main__":
    main()
