#!/usr/bin/env python3
"""The proxy-fidelity study under two contact models, design by design.

    /usr/bin/python3 scripts/contact_fidelity.py --rolling ROLLING_DIR --hybrid HYBRID_DIR [DIR ...] \\
        [--out compare.json]

ROLLING_DIR is a finished `fizzy study proxy-fidelity` (its result.json); each HYBRID_DIR a
`fizzy study proxy-fidelity --contact hybrid` folder, finished or not: its per-design records
(DIR/designs/*.json, one VMC row and one PPO training per design) are matched to the rolling
study's designs by the design itself, so a hybrid study over a subset of the designs (fewer
LHS points, or stopped early) is compared on the designs it finished. For the matched designs
it prints one row per design (proxy, 500-trial VMC mean and PPO score under each model) and:

  * under hybrid: Spearman rho and Kendall tau_b of the proxy against PPO, and of the
    500-trial VMC mean against PPO; the top-20 % overlap; the proxy's best design, PPO's best
    and the regret, as the study's summary reports them (the same formulas: ties averaged);
  * across models: Spearman rho of rolling PPO against hybrid PPO (do the two models rank
    bodies alike for the learner?), and of the proxies and VMC rows;
  * the rolling study's statistics on the same designs, for a like-for-like comparison.

Intervals are percentile bootstraps over the designs (2,000 resamples, numpy seed 6; a
resample with a constant column is skipped, as rank_stats.hpp does). A design whose hybrid
PPO training diverged (record "diverged") is scored 20 s as the study scores it, marked, and
the hybrid statistics are given also without such designs.
"""
import argparse
import glob
import json
import math
import os
import sys

import numpy as np
from scipy import stats


def load_hybrid(dirs):
    """design JSON (dumped, sorted keys) -> {"vmc": record, "ppo": record}."""
    by = {}
    for d in dirs:
        files = glob.glob(os.path.join(d, "designs", "*.json"))
        if not files:
            sys.exit(f"contact_fidelity.py: --hybrid: '{d}' has no designs/*.json records")
        for f in files:
            with open(f) as fh:
                r = json.load(fh)
            job = r["job"]
            if job["kind"] == "vmc_row":
                if job["proxy"].get("contact") != "hybrid":
                    sys.exit(f"contact_fidelity.py: '{f}' is not a hybrid record (run the study with --contact hybrid)")
                key, part = json.dumps(job["design"], sort_keys=True), "vmc"
            elif job["kind"] == "ppo_design":
                if job["training"].get("contact") != "hybrid":
                    sys.exit(f"contact_fidelity.py: '{f}' is not a hybrid record (run the study with --contact hybrid)")
                key, part = json.dumps(job["design"], sort_keys=True), "ppo"
            else:
                continue
            by.setdefault(key, {})[part] = r["result"]
    return by


def spearman(x, y):
    return float(stats.spearmanr(x, y).statistic)


def kendall(x, y):
    return float(stats.kendalltau(x, y, variant="b").statistic)


def boot(x, y, f, rng, B=2000):
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    est = f(x, y) if n >= 3 else float("nan")
    vals = []
    for _ in range(B):
        i = rng.integers(0, n, n)
        if np.all(x[i] == x[i][0]) or np.all(y[i] == y[i][0]):
            continue
        vals.append(f(x[i], y[i]))
    vals = [v for v in vals if math.isfinite(v)]
    if len(vals) < 10:
        return {"estimate": est, "ci95": [None, None], "resamples": len(vals)}
    return {"estimate": est, "ci95": [float(np.percentile(vals, 2.5)), float(np.percentile(vals, 97.5))],
            "resamples": len(vals)}


def lowest(v, k):
    # Lowest k, ties by index (stable), as rank_stats.hpp lowest_k.
    return [int(i) for i in np.argsort(np.asarray(v, float), kind="stable")[:k]]


def summary(labels, proxy, vmc, ppo, seed=6, top_fraction=0.2):
    n = len(labels)
    rng = np.random.default_rng(seed)
    k = max(1, int(round(top_fraction * n)))
    bp, bq = lowest(proxy, 1)[0], lowest(ppo, 1)[0]
    ranks = stats.rankdata(ppo)
    return {
        "designs": n,
        "spearman_proxy_ppo": boot(proxy, ppo, spearman, rng),
        "kendall_proxy_ppo": boot(proxy, ppo, kendall, rng),
        "spearman_vmc500_ppo": boot(vmc, ppo, spearman, rng),
        "spearman_proxy_vmc500": boot(proxy, vmc, spearman, rng),
        "top_k": k,
        "top_overlap": len(set(lowest(proxy, k)) & set(lowest(ppo, k))) / k,
        "top_by_proxy": [labels[i] for i in lowest(proxy, k)],
        "top_by_ppo": [labels[i] for i in lowest(ppo, k)],
        "proxy_best": labels[bp],
        "ppo_best": labels[bq],
        "regret_s": float(ppo[bp] - ppo[bq]),
        "ppo_rank_of_proxy_best": float(ranks[bp]),
    }


def fmt_ci(s):
    lo, hi = s["ci95"]
    ci = "n/a" if lo is None else f"{lo:.2f}, {hi:.2f}"
    return f"{s['estimate']:.2f} [{ci}]"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rolling", required=True, help="finished rolling study folder (result.json)")
    ap.add_argument("--hybrid", required=True, nargs="+", help="hybrid study folder(s) (designs/*.json)")
    ap.add_argument("--out", help="write the comparison as JSON")
    a = ap.parse_args(argv)
    path = os.path.join(a.rolling, "result.json")
    if not os.path.exists(path):
        sys.exit(f"contact_fidelity.py: --rolling: '{path}' does not exist")
    with open(path) as f:
        rolling = json.load(f)
    if "contact" in rolling["settings"]:
        sys.exit(f"contact_fidelity.py: --rolling: '{path}' is a {rolling['settings']['contact']} study")
    hyb = load_hybrid(a.hybrid)

    rows = []
    for d in rolling["designs"]:
        h = hyb.get(json.dumps(d["design"], sort_keys=True), {})
        if "vmc" not in h or "ppo" not in h:
            continue
        hv, hp = h["vmc"], h["ppo"]
        rows.append({
            "label": d["label"], "group": d["group"],
            "rolling": {"proxy": d["proxy"], "vmc_mean": d["vmc"]["mean_time_s"], "vmc_success": d["vmc"]["success_rate"],
                        "ppo": d["ppo"]["score"], "ppo_success": d["ppo"]["summary"]["success_rate"]},
            "hybrid": {"proxy": hv["proxy_score"], "vmc_mean": hv["summary"]["mean_time_s"],
                       "vmc_success": hv["summary"]["success_rate"],
                       "vmc_sliding": hv["summary"]["modes"]["sliding_time_share"],
                       "vmc_painleve": hv["summary"]["modes"]["painleve_rate"],
                       "ppo": hp["score"],
                       "ppo_success": None if hp["summary"] is None else hp["summary"]["success_rate"],
                       "ppo_sliding": None if hp["summary"] is None else hp["summary"]["modes"]["sliding_time_share"],
                       "diverged": "diverged" in hp},
        })
    if len(rows) < 3:
        sys.exit(f"contact_fidelity.py: only {len(rows)} designs are in both studies (need 3)")

    def col(side, key, sel=None):
        return [r[side][key] for r in rows if sel is None or sel(r)]

    labels = [r["label"] for r in rows]
    out = {"designs": labels,
           "rows": rows,
           "hybrid": summary(labels, col("hybrid", "proxy"), col("hybrid", "vmc_mean"), col("hybrid", "ppo")),
           "rolling_same_designs": summary(labels, col("rolling", "proxy"), col("rolling", "vmc_mean"),
                                           col("rolling", "ppo")),
           "across": {}}
    rng = np.random.default_rng(7)
    for key in ("ppo", "proxy", "vmc_mean"):
        out["across"][key] = boot(col("rolling", key), col("hybrid", key), spearman, rng)
    fine = [r for r in rows if not r["hybrid"]["diverged"]]
    if len(fine) < len(rows) and len(fine) >= 3:
        fl = [r["label"] for r in fine]
        out["hybrid_without_diverged"] = summary(fl, [r["hybrid"]["proxy"] for r in fine],
                                                 [r["hybrid"]["vmc_mean"] for r in fine],
                                                 [r["hybrid"]["ppo"] for r in fine])

    print("| design | proxy rolling / hybrid | VMC 500 mean rolling / hybrid (success) | PPO score rolling / hybrid (success) |")
    print("|---|---|---|---|")
    for r in rows:
        ro, hy = r["rolling"], r["hybrid"]
        ps = "diverged" if hy["diverged"] else f"{100 * hy['ppo_success']:.1f} %"
        print(f"| `{r['label']}` | {ro['proxy']:.2f} / {hy['proxy']:.2f} s | {ro['vmc_mean']:.2f} / {hy['vmc_mean']:.2f} s "
              f"({100 * ro['vmc_success']:.1f} / {100 * hy['vmc_success']:.1f} %) | {ro['ppo']:.2f} / {hy['ppo']:.2f} s "
              f"({100 * ro['ppo_success']:.1f} / {ps}) |")
    for name in ("hybrid", "rolling_same_designs", "hybrid_without_diverged"):
        if name not in out:
            continue
        s = out[name]
        print(f"{name} ({s['designs']} designs): Spearman proxy-PPO {fmt_ci(s['spearman_proxy_ppo'])}, "
              f"Kendall {fmt_ci(s['kendall_proxy_ppo'])}, Spearman VMC500-PPO {fmt_ci(s['spearman_vmc500_ppo'])}, "
              f"proxy-VMC500 {fmt_ci(s['spearman_proxy_vmc500'])}; top {s['top_k']} overlap {s['top_overlap']:.2f}; "
              f"proxy's best {s['proxy_best']} (PPO rank {s['ppo_rank_of_proxy_best']:g}), PPO's best {s['ppo_best']}, "
              f"regret {s['regret_s']:.2f} s")
    print("rolling vs hybrid, Spearman over the designs: " +
          ", ".join(f"{k} {fmt_ci(v)}" for k, v in out["across"].items()))
    if a.out:
        with open(a.out, "w") as f:
            json.dump(out, f, indent=2)
            f.write("\n")


if __name__ == "__main__":
    main()
