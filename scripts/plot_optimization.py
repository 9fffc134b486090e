#!/usr/bin/python3
"""Figure 3 of the paper from a design-search history.csv: mean +- std of the population's
score (VMC time to target, s) per generation, with the best of each generation.

    /usr/bin/python3 scripts/plot_optimization.py --history DIR/history.csv --out DIR/figure3.png

With several --history files (and --label for each) the curves share one plot, e.g. to
compare runs. With --compare the plot is the best score so far against evaluations instead,
one line per label (the median over the files sharing a label, the range shaded): the
optimizer comparison of docs/optimization.md. The PNG is written to a temporary file and renamed, so it is never half-written.
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_history(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"plot_optimization.py: '{path}' has no generations")
    for key in ("generation", "mean", "std", "best"):
        if key not in rows[0]:
            raise SystemExit(f"plot_optimization.py: '{path}' lacks column '{key}'")
    for key in ("evaluations", "best_so_far"):
        if key not in rows[0]:
            raise SystemExit(f"plot_optimization.py: '{path}' lacks column '{key}'")
    g = [int(r["generation"]) for r in rows]
    mean = [float(r["mean"]) for r in rows]
    std = [float(r["std"]) for r in rows]
    best = [float(r["best"]) for r in rows]
    evals = [int(r["evaluations"]) for r in rows]
    best_so_far = [float(r["best_so_far"]) for r in rows]
    return g, mean, std, best, evals, best_so_far


def plot_compare(ax, histories, labels):
    """Median and range over runs of one label of the best score so far vs evaluations."""
    groups = {}
    for path, label in zip(histories, labels):
        groups.setdefault(label, []).append(read_history(path))
    for label, runs in groups.items():
        n = min(len(r[4]) for r in runs)
        evals = runs[0][4][:n]
        cols = [sorted(r[5][i] for r in runs) for i in range(n)]
        med = [c[len(c) // 2] if len(c) % 2 else 0.5 * (c[len(c) // 2 - 1] + c[len(c) // 2]) for c in cols]
        line, = ax.plot(evals, med, lw=1.6, label=f"{label} (n={len(runs)})")
        if len(runs) > 1:
            ax.fill_between(evals, [c[0] for c in cols], [c[-1] for c in cols],
                            color=line.get_color(), alpha=0.15, lw=0)
    ax.set_xlabel("evaluations (designs scored)")
    ax.set_ylabel("best proxy score so far (s)")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--history", action="append", required=True, help="history.csv (repeatable)")
    p.add_argument("--label", action="append", default=[], help="legend label per --history")
    p.add_argument("--out", required=True, help="PNG file")
    p.add_argument("--title", default=None)
    p.add_argument("--compare", action="store_true",
                   help="best score so far vs evaluations, median over runs per label")
    a = p.parse_args()
    if a.label and len(a.label) != len(a.history):
        raise SystemExit("plot_optimization.py: give one --label per --history")
    if a.compare and not a.label:
        raise SystemExit("plot_optimization.py: --compare needs one --label per --history")

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=150)
    if a.compare:
        plot_compare(ax, a.history, a.label)
        ax.set_title(a.title or "Optimizers on the VMC proxy at equal budgets")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        tmp = a.out + ".tmp.png"
        fig.savefig(tmp)
        os.replace(tmp, a.out)
        return 0
    for k, path in enumerate(a.history):
        g, mean, std, best, _, _ = read_history(path)
        label = a.label[k] if a.label else None
        lo = [m - s for m, s in zip(mean, std)]
        hi = [m + s for m, s in zip(mean, std)]
        line, = ax.plot(g, mean, lw=1.8, label=(label + ": " if label else "") + "population mean")
        ax.fill_between(g, lo, hi, color=line.get_color(), alpha=0.25, lw=0,
                        label="± std" if not label else None)
        ax.plot(g, best, ls="--", lw=1.0, color=line.get_color(),
                label=(label + ": " if label else "") + "generation best")
    ax.set_xlabel("generation")
    ax.set_ylabel("mean time to target (s)")
    ax.set_title(a.title or "CMA-ES design search (VMC proxy)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    tmp = a.out + ".tmp.png"
    fig.savefig(tmp)
    os.replace(tmp, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
