#!/usr/bin/env python3
"""Training curves from `fizzy train` progress.csv files, in the style of the paper's
Figure 4 (episode return against environment steps; one line per run, the shaded band
spanning the runs of one label when several seeds share a label).

Usage:
  /usr/bin/python3 scripts/plot_training.py RUN/progress.csv [...] [--label L ...] -o OUT.png
  [--title T] [--metric ep_return_mean|success_rate|eval_return|eval_success_rate]
  [--reference Y --reference-label L]

Several CSVs with the same --label are seeds of one configuration: drawn as the mean with
a min-max band. Matplotlib's Agg backend: no display needed.
"""
import argparse
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402


# The training metrics are means over the last 100 episodes (SB3's ep_info_buffer); a row
# logged before 100 episodes exist averages fewer (a first success is a "100 %" point), so
# such rows are not drawn.
WINDOW = 100
WINDOWED = ("ep_return_mean", "success_rate")


def read(path, metric):
    steps, values = [], []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            v = row.get(metric, "")
            if v in ("", "nan", "NaN", "-nan"):
                continue
            if metric in WINDOWED and row.get("episodes", "") and float(row["episodes"]) < WINDOW:
                continue
            steps.append(float(row["steps"]))
            values.append(float(v) * (100.0 if metric.endswith("success_rate") else 1.0))
    return steps, values


def interp(x, xs, ys):
    if x <= xs[0]:
        return ys[0]
    for i in range(1, len(xs)):
        if x <= xs[i]:
            t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]) if xs[i] > xs[i - 1] else 1.0
            return ys[i - 1] + t * (ys[i] - ys[i - 1])
    return ys[-1]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("csv", nargs="+")
    p.add_argument("--label", action="append", default=[])
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--title", default="")
    p.add_argument("--metric", default="ep_return_mean", choices=["ep_return_mean", "success_rate", "eval_return", "eval_success_rate"],
                   help="training episodes (last-100 window) or deterministic evaluations")
    p.add_argument("--xscale", default="auto", choices=["auto", "linear", "log"],
                   help="steps axis; auto: log when the runs' lengths differ more than 10x "
                        "(a 200k-step SAC run beside a 4M-step PPO run)")
    p.add_argument("--reference", type=float, action="append", default=[])
    p.add_argument("--reference-label", action="append", default=[])
    a = p.parse_args()
    labels = a.label + [None] * (len(a.csv) - len(a.label))
    if len(labels) > len(a.csv):
        sys.exit("more --label than CSV files")
    groups = {}
    for path, label in zip(a.csv, labels):
        groups.setdefault(label or path, []).append(read(path, a.metric))

    fig, ax = plt.subplots(figsize=(5.0, 3.4), dpi=150)
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    for k, (label, runs) in enumerate(groups.items()):
        runs = [r for r in runs if r[0]]
        if not runs:
            continue
        c = colors[k % len(colors)]
        if len(runs) == 1:
            ax.plot(runs[0][0], runs[0][1], color=c, lw=1.5, label=label)
            continue
        grid = sorted({s for r in runs for s in r[0] if s <= min(rr[0][-1] for rr in runs)})
        vals = [[interp(s, r[0], r[1]) for s in grid] for r in runs]
        mean = [sum(v[i] for v in vals) / len(vals) for i in range(len(grid))]
        lo = [min(v[i] for v in vals) for i in range(len(grid))]
        hi = [max(v[i] for v in vals) for i in range(len(grid))]
        ax.plot(grid, mean, color=c, lw=1.5, label=f"{label} (mean of {len(runs)})")
        ax.fill_between(grid, lo, hi, color=c, alpha=0.25, lw=0)
    for i, y in enumerate(a.reference):
        lab = a.reference_label[i] if i < len(a.reference_label) else None
        ax.axhline(y, color="gray", ls="--", lw=1, label=lab)
    ends = [r[0][-1] for runs in groups.values() for r in runs if r[0]]
    log_x = a.xscale == "log" or (a.xscale == "auto" and ends and max(ends) > 10 * min(ends))
    if log_x:
        ax.set_xscale("log")

    def steps_label(x, _pos):
        return f"{x / 1e6:g}M" if abs(x) >= 1e6 else (f"{x / 1e3:g}k" if x else "0")

    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(steps_label))
    if log_x:
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("environment steps" + (" (log scale)" if log_x else ""))
    names = {"ep_return_mean": "episode return (training, last 100)",
             "success_rate": "success rate, % (training, last 100)",
             "eval_return": "episode return (deterministic eval)",
             "eval_success_rate": "success rate, % (deterministic eval)"}
    ax.set_ylabel(names[a.metric])
    if a.title:
        ax.set_title(a.title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.output)


if __name__ == "__main__":
    main()
