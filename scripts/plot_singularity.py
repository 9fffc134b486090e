#!/usr/bin/env -S /usr/bin/python3
"""Figure for `fizzy singularity`: success rate and median time to target against the
initial singularity index |s|, with and without stiffening, one column per design.

  plot_singularity.py OUT/singularity.json OUT/singularity.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    data = json.load(open(sys.argv[1]))
    designs = [k for k, v in data.items() if isinstance(v, dict) and "runs" in v]
    fig, axes = plt.subplots(2, len(designs), figsize=(5 * len(designs), 7), squeeze=False)
    for ci, name in enumerate(designs):
        for run in data[name]["runs"]:
            bins = run["bins"]
            mids = [(b["abs_s_lo"] + b["abs_s_hi"]) / 2 for b in bins]
            label = "stiffened 1/(1-|s|+eps)" if run["stiffen"] else "plain gain K"
            style = "o-" if run["stiffen"] else "s--"
            axes[0][ci].plot(mids, [100 * b["success_rate"] for b in bins], style, label=label)
            axes[1][ci].plot(mids, [b["median_time_s"] if b["median_time_s"] is not None else float("nan")
                                    for b in bins], style, label=label)
            for m, b in zip(mids, bins):
                if run["stiffen"]:
                    axes[0][ci].annotate(str(b["trials"]), (m, 2), ha="center", fontsize=7, color="gray")
        axes[0][ci].set_title(f"{name}: success vs initial |s|")
        axes[0][ci].set_ylabel("success rate / %")
        axes[0][ci].set_ylim(0, 105)
        axes[1][ci].set_ylabel("median time to target / s")
        axes[1][ci].set_ylim(0, 21)
        for r in range(2):
            axes[r][ci].set_xlabel("initial |s| (0: axle across the goal, 1: aligned)")
            axes[r][ci].grid(alpha=0.3)
            axes[r][ci].legend(fontsize=8)
    fig.suptitle(f"VMC and the singularity ({data['trials']} trials per setting, seed {data['seed']}; "
                 "grey: trials per bin)")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=100)


if __name__ == "__main__":
    main()
