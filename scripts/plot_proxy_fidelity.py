#!/usr/bin/env python3
"""Proxy-fidelity scatter (fizzy study proxy-fidelity): PPO score against the VMC proxy.

Reads DIR/designs.csv (label, group, the six parameters, proxy, vmc_mean_time, ...,
ppo_score, ...), writes a PNG. Lower is better on both axes (mean time to target, s,
failures counted as 20 s). Presets and the CMA-ES/VMC path are marked.
"""
import argparse
import csv

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--csv", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    with open(args.csv, newline="") as f:
        rows = list(csv.DictReader(f))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    style = {
        "lhs": dict(marker="o", color="0.55", label="Latin hypercube"),
        "path": dict(marker="s", color="tab:blue", label="CMA-ES/VMC path"),
        "preset": dict(marker="*", color="tab:red", s=160, label="presets"),
    }
    for ax, xkey, xlabel in (
        (axes[0], "proxy", "VMC proxy, 20 trials (s)"),
        (axes[1], "vmc_mean_time", "VMC mean time, 500 trials (s)"),
    ):
        for group, st in style.items():
            pts = [r for r in rows if r["group"] == group]
            if not pts:
                continue
            kw = dict(st)
            s = kw.pop("s", 36)
            ax.scatter([float(r[xkey]) for r in pts], [float(r["ppo_score"]) for r in pts], s=s, **kw)
        for r in rows:
            if r["group"] in ("preset", "path"):
                ax.annotate(r["label"], (float(r[xkey]), float(r["ppo_score"])), fontsize=7,
                            xytext=(4, 3), textcoords="offset points")
        lo = min(min(float(r[xkey]) for r in rows), min(float(r["ppo_score"]) for r in rows))
        ax.plot([lo, 20], [lo, 20], color="0.8", lw=0.8, zorder=0)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("PPO score, 500 trials (s)")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8)
    fig.suptitle("Does the VMC proxy rank designs as PPO does? (lower is better)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)


if __name__ == "__main__":
    main()
