#!/usr/bin/env -S /usr/bin/python3
"""Draw one or more `fizzy simulate` CSVs into one PNG.

Panels: path of the centre in the floor plane, block angle phi, total energy, normal force
and friction demand |F_t|/(mu N) (the rolling model is physical while N > 0 and the ratio
stays below 1).

    scripts/plot_simulation.py passive.csv driven.csv -o roll.png [--title TEXT]
"""
import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLUMNS = ["t", "x", "y", "phi", "energy", "normal_force", "friction_ratio"]


def read_csv(path):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise SystemExit(f"{path}: not a fizzy simulate CSV (missing {', '.join(missing)})")
        data = {c: [] for c in COLUMNS}
        for row in reader:
            for c in COLUMNS:
                data[c].append(float(row[c]))  # float() reads "inf" too
    if not data["t"]:
        raise SystemExit(f"{path}: no rows")
    return data


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", nargs="+", help="CSV files written by fizzy simulate")
    ap.add_argument("-o", "--output", required=True, help="PNG file to write")
    ap.add_argument("--title", default="Fizzy ball: reduced-coordinate simulation")
    args = ap.parse_args(argv)

    runs = [(os.path.splitext(os.path.basename(p))[0], read_csv(p)) for p in args.csv]

    fig = plt.figure(figsize=(13, 7.5), constrained_layout=True)
    grid = fig.add_gridspec(2, 3)
    ax_path = fig.add_subplot(grid[:, 0])
    ax_phi = fig.add_subplot(grid[0, 1])
    ax_energy = fig.add_subplot(grid[0, 2])
    ax_normal = fig.add_subplot(grid[1, 1], sharex=ax_phi)
    ax_fric = fig.add_subplot(grid[1, 2], sharex=ax_energy)

    for name, d in runs:
        (line,) = ax_path.plot(d["x"], d["y"], label=name)
        ax_path.plot(d["x"][0], d["y"][0], "o", color=line.get_color())
        ax_path.plot(d["x"][-1], d["y"][-1], "s", color=line.get_color())
        ax_phi.plot(d["t"], d["phi"], label=name)
        e0 = d["energy"][0]
        ax_energy.plot(d["t"], [e - e0 for e in d["energy"]], label=name)
        ax_normal.plot(d["t"], d["normal_force"], label=name)
        ratio = [r if math.isfinite(r) else float("nan") for r in d["friction_ratio"]]
        ax_fric.plot(d["t"], ratio, label=name)

    ax_path.set_title("path of the centre (o start, \u25a1 end)")
    ax_path.set_xlabel("x [m]")
    ax_path.set_ylabel("y [m]")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.grid(True, alpha=0.3)
    ax_path.legend(loc="best")

    ax_phi.set_title("block angle \u03c6")
    ax_phi.set_ylabel("\u03c6 [rad]")
    ax_energy.set_title("energy change E(t) \u2212 E(0)")
    ax_energy.set_ylabel("[J]")
    ax_normal.set_title("normal force N (lift-off at N \u2264 0)")
    ax_normal.set_ylabel("N [N]")
    ax_normal.axhline(0.0, color="k", lw=0.8)
    ax_fric.set_title("friction demand |F_t| / (\u03bc N)")
    ax_fric.set_ylabel("ratio")
    ax_fric.axhline(1.0, color="r", lw=0.8, ls="--", label="slip limit")
    for ax in (ax_phi, ax_energy, ax_normal, ax_fric):
        ax.grid(True, alpha=0.3)
    for ax in (ax_normal, ax_fric):
        ax.set_xlabel("t [s]")
    ax_fric.legend(loc="best")
    fig.suptitle(args.title)
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
