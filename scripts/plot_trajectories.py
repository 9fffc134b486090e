#!/usr/bin/env -S /usr/bin/python3
"""Paper Figures 2 and 5 from `fizzy evaluate --goals K --trajectories FILE` CSVs.

  plot_trajectories.py --mode paths  --panel "VMC, original=a.csv" ... --columns 3 --out fig2.png
  plot_trajectories.py --mode finals --panel ... --out fig5.png

paths: every trajectory, a circle at its end on success, a cross on timeout (Fig. 2).
finals: only the final positions (Fig. 5). One colour per goal; goals drawn as stars.
"""
import argparse
import csv
import math
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    trials = defaultdict(lambda: {"x": [], "y": []})
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            t = trials[int(row["trial"])]
            t["goal"] = int(row["goal"])
            t["success"] = row["success"] == "1"
            t["target"] = (float(row["target_x"]), float(row["target_y"]))
            t["x"].append(float(row["x"]))
            t["y"].append(float(row["y"]))
    return [trials[k] for k in sorted(trials)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--panel", action="append", required=True, help="TITLE=FILE.csv (repeat)")
    ap.add_argument("--mode", choices=["paths", "finals"], default="paths")
    ap.add_argument("--columns", type=int, default=3)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    panels = []
    for p in args.panel:
        if "=" not in p:
            sys.exit(f"--panel '{p}': expected TITLE=FILE")
        title, path = p.split("=", 1)
        panels.append((title, load(path)))
    cols = min(args.columns, len(panels))
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.2 * rows), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for ax, (title, trials) in zip(axes.flat, panels):
        lim = 0.5
        goals = {}
        for t in trials:
            c = cmap(t["goal"] % 10)
            goals[t["goal"]] = t["target"]
            if args.mode == "paths":
                ax.plot(t["x"], t["y"], color=c, lw=0.6, alpha=0.6)
            marker = "o" if t["success"] else "x"
            ax.plot(t["x"][-1], t["y"][-1], marker, color=c, ms=4, mfc="none" if t["success"] else c)
            lim = max(lim, max(map(abs, t["x"])), max(map(abs, t["y"])))
        for g, (gx, gy) in goals.items():
            ax.plot(gx, gy, "*", color=cmap(g % 10), ms=14, mec="k")
            ax.add_patch(plt.Circle((gx, gy), 0.2, fill=False, color=cmap(g % 10), ls="--"))
        n_ok = sum(t["success"] for t in trials)
        ax.set_title(f"{title}\n{n_ok}/{len(trials)} reached", fontsize=10)
        ax.plot(0, 0, "k+", ms=10)
        lim = min(lim * 1.05, 6.0)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xlabel("x / m")
        ax.set_ylabel("y / m")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
