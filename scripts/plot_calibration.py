#!/usr/bin/python3
"""Figure of a `fizzy calibrate` run: the objective F = sum of squared scaled residuals per
generation (best so far and population mean), and the 1-D profile of F through the fit for
each fitted constant with the F_min + 1 line (the one-sigma region).

    /usr/bin/python3 scripts/plot_calibration.py --dir DIR --out DIR/calibration.png

Reads DIR/convergence.csv, DIR/profile.csv and DIR/calibration.json (docs/calibration.md).
The PNG is written to a temporary file and renamed, so it is never half-written.
"""
import argparse
import csv
import json
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

UNITS = {"tau_max": "N m", "no_load_speed": "rad/s", "K": "", "epsilon": "", "carrot": "m"}
LOG = {"tau_max": True, "no_load_speed": True, "K": True, "epsilon": False, "carrot": True}


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dir", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    conv = read_csv(os.path.join(a.dir, "convergence.csv"))
    prof = read_csv(os.path.join(a.dir, "profile.csv"))
    with open(os.path.join(a.dir, "calibration.json")) as f:
        cal = json.load(f)
    f_fit = cal["objective"]
    names = []
    for r in prof:
        if r["constant"] not in names:
            names.append(r["constant"])
    panels = 1 + len(names)
    cols = 3
    rows = math.ceil(panels / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), squeeze=False)
    ax = axes[0][0]
    g = [int(r["generation"]) for r in conv]
    ax.semilogy(g, [float(r["best_so_far"]) for r in conv], label="best so far")
    ax.semilogy(g, [float(r["mean"]) for r in conv], label="population mean", alpha=0.7)
    ax.set_xlabel("generation")
    ax.set_ylabel("F = sum of r^2")
    ax.set_title("CMA-ES convergence")
    ax.legend(fontsize=8)
    for k, name in enumerate(names):
        ax = axes[(k + 1) // cols][(k + 1) % cols]
        pts = [r for r in prof if r["constant"] == name]
        x = [float(r["value"]) for r in pts]
        y = [float(r["objective"]) for r in pts]
        ax.semilogy(x, y, "o-", ms=3)  # the 20 s cap of p95 makes a cliff of ~6e4
        ax.axhline(f_fit + 1.0, color="grey", ls="--", lw=1, label="F_fit + 1")
        ax.axvline(cal["constants"][name], color="C3", lw=1, label="fit")
        if LOG.get(name, False):
            ax.set_xscale("log")
        unit = UNITS.get(name, "")
        ax.set_xlabel(name + (f" ({unit})" if unit else ""))
        ax.set_ylabel("F")
        ax.set_title(f"profile of {name}")
        ax.legend(fontsize=8)
    for k in range(panels, rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.tight_layout()
    tmp = a.out + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, a.out)


if __name__ == "__main__":
    main()
