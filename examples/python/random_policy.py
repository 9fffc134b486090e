#!/usr/bin/env python3
"""A random policy on fizzy.GoalEnv: the Gymnasium loop, and what chance alone achieves.

    /usr/bin/python3 examples/python/random_policy.py --episodes 10 --seed 0
"""
import argparse

import numpy as np

import fizzy


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--design", default="original")
    args = p.parse_args()

    env = fizzy.GoalEnv(design=args.design)
    env.action_space.seed(args.seed)
    obs, info = env.reset(seed=args.seed)  # later episodes continue the seeded stream
    successes, returns = 0, []
    for episode in range(args.episodes):
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            total += reward
            done = terminated or truncated
        successes += info["success"]
        returns.append(total)
        print(f"episode {episode}: return {total:8.2f}  {'reached' if info['success'] else 'timeout'} "
              f"at t = {info['time']:5.2f} s, final distance {info['distance']:.2f} m"
              f"{'  (contact flags)' if info['lift_off'] or info['friction_exceeded'] else ''}")
        obs, info = env.reset()
    print(f"random policy: {successes}/{args.episodes} reached, mean return {np.mean(returns):.2f}")


if __name__ == "__main__":
    main()
