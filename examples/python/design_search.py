#!/usr/bin/env python3
"""The body search driven from Python: a cross-entropy method in numpy over the six design
parameters, each generation scored in one call to fizzy.vmc_proxy (the C++ proxy of
`fizzy optimize`, parallel over designs and trials). Any optimizer works the same way
(pycma's ask/tell, nevergrad, optuna): hand it a function of a batch of parameter rows.

    /usr/bin/python3 examples/python/design_search.py --generations 20 --population 40
"""
import argparse

import numpy as np

import fizzy


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--generations", type=int, default=20)
    p.add_argument("--population", type=int, default=40)
    p.add_argument("--trials", type=int, default=20, help="proxy trials per design")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--final-trials", type=int, default=200)
    args = p.parse_args()

    lo, hi = np.array(fizzy.DESIGN_LOWER), np.array(fizzy.DESIGN_UPPER)
    rng = np.random.default_rng(args.seed)
    base = fizzy.Design.preset("original")
    # Search in [0, 1]^6 (bounds of the paper's Table III), starting at the original body.
    mean = (base.params - lo) / (hi - lo)
    std = np.full(6, 0.3)
    n_elite = max(2, args.population // 5)
    best = (np.inf, None)
    for g in range(args.generations):
        z = np.clip(mean + std * rng.standard_normal((args.population, 6)), 0.0, 1.0)
        thetas = lo + z * (hi - lo)
        # Common random numbers within a generation, fresh trials per generation.
        scores = fizzy.vmc_proxy(thetas, trials=args.trials, seed=args.seed * 1000 + g, threads=args.threads)
        order = np.argsort(scores)
        elite = z[order[:n_elite]]
        mean = elite.mean(axis=0)
        std = np.maximum(elite.std(axis=0), 0.02)
        if scores[order[0]] < best[0]:
            best = (scores[order[0]], thetas[order[0]])
        print(f"generation {g:3d}: best {scores[order[0]]:6.2f} s  mean {scores.mean():6.2f} s  "
              f"infeasible {int(np.sum(scores == 20.0))}")

    names = fizzy.DESIGN_PARAM_NAMES
    print("best parameters: " + ", ".join(f"{n} = {v:.4f}" for n, v in zip(names, best[1])))
    found = base.with_params(best[1]) if np.isfinite(best[0]) and best[0] < 20.0 else base
    for name, d in (("original", base), ("found", found)):
        r = fizzy.evaluate("vmc", design=d, trials=args.final_trials, seed=0, threads=args.threads)
        print(f"VMC on {name:<8}: success {100 * r['success_rate']:5.1f} %, median time {r['median_time_s']:.2f} s")


if __name__ == "__main__":
    main()
