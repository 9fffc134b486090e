#!/usr/bin/env python3
"""One controller on the same trials under three simulators, with paired statistics.

    PYTHONPATH=build/python /usr/bin/python3 scripts/contact_compare.py \
        --controller vmc --design original --trials 500 --seed 0 --out vmc.json

Runs fizzy.evaluate (the harness of `fizzy evaluate`) on the analytic backend with
--contact rolling and --contact hybrid and on MuJoCo (--backend mujoco), on one trial set
(common random numbers: trial i starts from the same state towards the same target under
every simulator), and compares them trial by trial:

  * success: rate with its Wilson 95 % interval; per pair the discordant counts and the
    exact two-sided McNemar p-value (binomial test on the discordant pairs);
  * time to target (failures count as the 20 s limit, as in Table I): median, and per pair
    a paired bootstrap 95 % interval of the difference of medians (trials resampled
    together) and the Wilcoxon signed-rank p-value of the per-trial differences;
  * per-trial agreement with MuJoCo: share of trials with the same outcome, and the mean
    |time difference|, for rolling and for hybrid, with the paired test of the two.

The statistics are SciPy's (scipy.stats); the numbers go to --out as JSON and a short
table to standard output. docs/dynamics.md §12 records the runs.
"""
import argparse
import json
import math
import os
import sys

import numpy as np
from scipy import stats

import fizzy

SIMS = [("rolling", dict(backend="analytic", contact="rolling")),
        ("hybrid", dict(backend="analytic", contact="hybrid")),
        ("mujoco", dict(backend="mujoco"))]


def wilson(k, n, z=1.959963984540054):
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return [c - h, c + h]


def paired_median_diff_ci(a, b, rng, B=5000):
    """95 % percentile bootstrap of median(b) - median(a), trials resampled together."""
    n = len(a)
    idx = rng.integers(0, n, size=(B, n))
    d = np.median(b[idx], axis=1) - np.median(a[idx], axis=1)
    return [float(np.percentile(d, 2.5)), float(np.percentile(d, 97.5))]


def mcnemar(sa, sb):
    n01 = int(np.sum(~sa & sb))
    n10 = int(np.sum(sa & ~sb))
    p = 1.0 if n01 + n10 == 0 else float(stats.binomtest(n01, n01 + n10, 0.5).pvalue)
    return n01, n10, p


def wilcoxon_p(d):
    d = d[d != 0]
    return 1.0 if len(d) == 0 else float(stats.wilcoxon(d).pvalue)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--controller", default="vmc", help="vmc or a policy file / training folder")
    ap.add_argument("--design", default="original")
    ap.add_argument("--trials", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--bootstrap-seed", type=int, default=1)
    ap.add_argument("--constants", default="spec",
                    help="motor constants of a preset design: spec, paper-calibrated or a JSON file (as `fizzy evaluate`)")
    ap.add_argument("--out", required=True, help="JSON file for the numbers")
    a = ap.parse_args(argv)
    if a.trials < 2:
        sys.exit("contact_compare.py: --trials must be >= 2")

    runs = {}
    for name, kw in SIMS:
        r = fizzy.evaluate(a.controller, a.design, trials=a.trials, seed=a.seed, threads=a.threads,
                           constants=a.constants, return_trials=True, **kw)
        t = r.pop("trial_results")
        runs[name] = {"summary": r,
                      "success": np.array([x["success"] for x in t], dtype=bool),
                      "time": np.array([x["time"] for x in t], dtype=float),
                      "flagged": np.array([x["lift_off"] or x["friction_exceeded"] for x in t], dtype=bool),
                      "flight_s": np.array([x["time_flight"] for x in t], dtype=float),
                      "sliding_s": np.array([x["time_sliding"] for x in t], dtype=float)}
        print(f"{name}: {r['success_rate'] * 100:.1f} %, median {r['median_time_s']:.2f} s", file=sys.stderr)

    rng = np.random.default_rng(a.bootstrap_seed)
    out = {"controller": a.controller, "design": a.design, "constants": a.constants, "trials": a.trials, "seed": a.seed,
           "simulators": {}, "pairs": {}, "agreement_with_mujoco": {}}
    n = a.trials
    for name, r in runs.items():
        k = int(r["success"].sum())
        out["simulators"][name] = {
            "success_rate": k / n, "success_ci95": wilson(k, n),
            "median_time_s": float(np.median(r["time"])),
            "p05_time_s": float(np.percentile(r["time"], 5)), "p95_time_s": float(np.percentile(r["time"], 95)),
            "flagged_or_left_rolling_rate": float(r["flagged"].mean()),
            "mean_flight_s": float(r["flight_s"].mean()), "mean_sliding_s": float(r["sliding_s"].mean()),
            "summary": r["summary"]}
    for x, y in [("rolling", "mujoco"), ("hybrid", "mujoco"), ("rolling", "hybrid")]:
        rx, ry = runs[x], runs[y]
        n01, n10, p = mcnemar(rx["success"], ry["success"])
        out["pairs"][f"{x}_vs_{y}"] = {
            "success_diff": float(ry["success"].mean() - rx["success"].mean()),
            "discordant_only_second": n01, "discordant_only_first": n10, "mcnemar_p": p,
            "median_time_diff_s": float(np.median(ry["time"]) - np.median(rx["time"])),
            "median_time_diff_ci95": paired_median_diff_ci(rx["time"], ry["time"], rng),
            "wilcoxon_p": wilcoxon_p(ry["time"] - rx["time"])}
    mj = runs["mujoco"]
    err = {}
    for x in ("rolling", "hybrid"):
        same = runs[x]["success"] == mj["success"]
        err[x] = np.abs(runs[x]["time"] - mj["time"])
        out["agreement_with_mujoco"][x] = {"same_outcome_rate": float(same.mean()),
                                           "mean_abs_time_diff_s": float(err[x].mean()),
                                           "median_abs_time_diff_s": float(np.median(err[x]))}
    # Is hybrid closer to MuJoCo than rolling, trial by trial? (paired: |t_h - t_mj| vs |t_r - t_mj|)
    out["agreement_with_mujoco"]["hybrid_closer_wilcoxon_p"] = wilcoxon_p(err["hybrid"] - err["rolling"])
    same_r = runs["rolling"]["success"] == mj["success"]
    same_h = runs["hybrid"]["success"] == mj["success"]
    n01, n10, p = mcnemar(same_r, same_h)
    out["agreement_with_mujoco"]["same_outcome_mcnemar"] = {"only_hybrid_agrees": n01, "only_rolling_agrees": n10,
                                                            "p": p}
    # Written beside --out and renamed: a reader (contact_learned.py's reuse, the figure
    # script) never sees half a file.
    tmp = f"{a.out}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")
    os.replace(tmp, a.out)

    s = out["simulators"]
    print(f"{a.controller} on {a.design}, {n} trials, seed {a.seed}")
    for name in s:
        lo, hi = s[name]["success_ci95"]
        print(f"  {name:8s} success {100 * s[name]['success_rate']:5.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"
              f"  median {s[name]['median_time_s']:5.2f} s [{s[name]['p05_time_s']:.2f}, {s[name]['p95_time_s']:.2f}]")
    for k, v in out["pairs"].items():
        print(f"  {k:18s} success {100 * v['success_diff']:+5.1f} pts (McNemar p {v['mcnemar_p']:.3g}),"
              f" median {v['median_time_diff_s']:+.2f} s {np.round(v['median_time_diff_ci95'], 2).tolist()}"
              f" (Wilcoxon p {v['wilcoxon_p']:.3g})")
    ag = out["agreement_with_mujoco"]
    for x in ("rolling", "hybrid"):
        print(f"  {x:8s} vs MuJoCo: same outcome {100 * ag[x]['same_outcome_rate']:.1f} %,"
              f" mean |dt| {ag[x]['mean_abs_time_diff_s']:.2f} s")
    print(f"  hybrid closer than rolling (paired |dt|): Wilcoxon p {ag['hybrid_closer_wilcoxon_p']:.3g};"
          f" same-outcome McNemar p {ag['same_outcome_mcnemar']['p']:.3g}")


if __name__ == "__main__":
    main()
